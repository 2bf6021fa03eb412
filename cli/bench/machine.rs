//! The machine a run measured: figures mean little without the CPU, cores, memory, kernel and
//! build they came from.

use serde::Serialize;

/// What the figures were measured on.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// `model name` of /proc/cpuinfo.
    pub cpu_model: String,
    /// Logical cores this process may use.
    pub cores: u64,
    /// MemTotal of /proc/meminfo [GiB].
    pub memory_gib: f64,
    /// PRETTY_NAME of /etc/os-release.
    pub os: String,
    /// /proc/sys/kernel/osrelease.
    pub kernel: String,
    /// `release` or `debug`: a debug build is an order of magnitude slower.
    pub build_profile: &'static str,
    /// Version of this program.
    pub lifelong_version: &'static str,
    /// When the run started [s since the UNIX epoch].
    pub started_unix_s: u64,
}

fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// The value after `key` and a colon (or `=`) on the first line that starts with `key`.
fn field(text: &str, key: &str) -> Option<String> {
    text.lines().filter(|l| l.starts_with(key)).find_map(|l| {
        let (_, v) = l.split_once([':', '='])?;
        Some(v.trim().trim_matches('"').to_string())
    })
}

/// Reads the description from /proc and /etc; a missing field reads "unknown".
pub fn describe() -> Machine {
    let unknown = || "unknown".to_string();
    let cpuinfo = read("/proc/cpuinfo");
    let mem_kib: f64 = field(&read("/proc/meminfo"), "MemTotal")
        .and_then(|v| v.split_whitespace().next().and_then(|n| n.parse().ok()))
        .unwrap_or(0.0);
    Machine {
        cpu_model: field(&cpuinfo, "model name").unwrap_or_else(unknown),
        cores: std::thread::available_parallelism().map_or(1, |n| n.get() as u64),
        memory_gib: (mem_kib / (1024.0 * 1024.0) * 10.0).round() / 10.0,
        os: field(&read("/etc/os-release"), "PRETTY_NAME").unwrap_or_else(unknown),
        kernel: Some(read("/proc/sys/kernel/osrelease").trim().to_string())
            .filter(|k| !k.is_empty())
            .unwrap_or_else(unknown),
        build_profile: if cfg!(debug_assertions) { "debug" } else { "release" },
        lifelong_version: env!("CARGO_PKG_VERSION"),
        started_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
    }
}

pub fn print(m: &Machine) {
    println!(
        "Machine: {} ({} cores), {:.1} GiB, {}, kernel {}, {} build of lifelong {}",
        m.cpu_model, m.cores, m.memory_gib, m.os, m.kernel, m.build_profile, m.lifelong_version
    );
    if m.build_profile == "debug" {
        eprintln!("warning: a debug build; run target/release/lifelong bench for meaningful figures");
    }
}

#[cfg(test)]
mod tests {
    use super::field;

    #[test]
    fn fields_of_proc_and_os_release() {
        assert_eq!(field("processor\t: 0\nmodel name\t: Xeon\n", "model name").as_deref(), Some("Xeon"));
        assert_eq!(field("NAME=x\nPRETTY_NAME=\"Debian 12\"\n", "PRETTY_NAME").as_deref(), Some("Debian 12"));
        assert_eq!(field("", "MemTotal"), None);
    }
}
