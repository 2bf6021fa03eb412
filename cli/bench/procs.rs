//! The service processes a section starts: found beside this executable, their stderr kept in
//! a log for the error message, and killed when dropped so that no run leaves one behind.

use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Pids of the services running now, for the Ctrl-C handler: an interrupted process runs no
/// destructors, and a recorder left behind would record forever.
static RUNNING: Mutex<Vec<u32>> = Mutex::new(Vec::new());
/// Scratch directories in use, removed by the Ctrl-C handler too.
static SCRATCH: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// On Ctrl-C, kills the running services, removes the scratch directories and exits with
/// status 130.
pub fn kill_services_on_interrupt() -> Result<()> {
    ctrlc::set_handler(|| {
        let pids: Vec<u32> = RUNNING.lock().map(|p| p.clone()).unwrap_or_default();
        for pid in pids {
            let _ = Command::new("kill").args(["-KILL", &pid.to_string()]).status();
        }
        for dir in SCRATCH.lock().map(|d| d.clone()).unwrap_or_default() {
            let _ = std::fs::remove_dir_all(dir);
        }
        eprintln!("interrupted");
        std::process::exit(130);
    })
    .context("cannot install the Ctrl-C handler")
}

fn forget(pid: u32) {
    if let Ok(mut pids) = RUNNING.lock() {
        pids.retain(|&p| p != pid);
    }
}

/// The directory of the running executable, where cargo puts the service binaries too.
pub fn bin_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot locate the running executable")?;
    let dir = exe.parent().ok_or_else(|| anyhow!("no directory for {}", exe.display()))?;
    Ok(dir.to_path_buf())
}

/// A port on 127.0.0.1 that was free a moment ago.
pub fn free_port() -> Result<u16> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").context("cannot bind 127.0.0.1:0")?;
    Ok(listener.local_addr()?.port())
}

/// The Zenoh endpoint of a loopback port.
pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A running service, killed if still running when dropped.
pub struct Service {
    name: String,
    child: Child,
    log: PathBuf,
}

impl Service {
    /// Starts `lifelong-<name>` from `bin_dir` with `args`, its stderr into `<work>/<name>.log`.
    pub fn spawn(bin_dir: &Path, work: &Path, name: &str, args: &[String]) -> Result<Self> {
        let exe = bin_dir.join(format!("lifelong-{name}"));
        if !exe.exists() {
            bail!(
                "{} not found: the bench starts the services from beside it (run cargo build --release)",
                exe.display()
            );
        }
        let log = work.join(format!("{name}.log"));
        let stderr =
            std::fs::File::create(&log).with_context(|| format!("cannot create {}", log.display()))?;
        let child = Command::new(&exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .with_context(|| format!("cannot start {}", exe.display()))?;
        if let Ok(mut pids) = RUNNING.lock() {
            pids.push(child.id());
        }
        Ok(Self { name: format!("lifelong-{name}"), child, log })
    }

    /// Its log so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// An error naming the service and quoting the end of its log.
    pub fn fail(&self, what: &str) -> anyhow::Error {
        let log = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = log.lines().collect();
        let tail = lines[lines.len().saturating_sub(8)..].join("\n");
        anyhow!("{} {what}; its log ends:\n{tail}", self.name)
    }

    /// Waits for the process to exit by itself, successfully, within `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> Result<()> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait()? {
                forget(self.child.id());
                return if status.success() {
                    Ok(())
                } else {
                    Err(self.fail(&format!("exited with {status}")))
                };
            }
            if Instant::now() >= deadline {
                return Err(self.fail(&format!("did not finish within {timeout:?}")));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// True while the process runs.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// SIGTERM (the services finish their files on it), then a clean exit within `timeout`.
    pub fn stop(&mut self, timeout: Duration) -> Result<()> {
        let pid = self.child.id().to_string();
        let status = Command::new("kill").args(["-TERM", &pid]).status();
        if !matches!(status, Ok(s) if s.success()) && self.running() {
            bail!("cannot signal {} (pid {pid})", self.name);
        }
        self.wait(timeout)
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        if self.running() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        forget(self.child.id());
    }
}

/// A scratch directory removed when dropped.
pub struct WorkDir(PathBuf);

impl WorkDir {
    pub fn new(what: &str) -> Result<Self> {
        let dir = std::env::temp_dir().join(format!("lifelong-bench-{what}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        if let Ok(mut dirs) = SCRATCH.lock() {
            dirs.push(dir.clone());
        }
        Ok(Self(dir))
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
        if let Ok(mut dirs) = SCRATCH.lock() {
            dirs.retain(|d| d != &self.0);
        }
    }
}

/// A simulator feeding one adapter, as the fleet and soak sections run them: on free loopback
/// ports, the adapter updating all along after a warm-up, the simulator waiting for the
/// adapter's tokens before its first sample and, at its end, for the adapter to take every
/// sample (at most 60 s).
pub struct SimAndAdapter {
    /// The adapter's listening port, where a bench subscriber connects.
    pub adapter_port: u16,
    sim_port: u16,
    settings: PathBuf,
}

impl SimAndAdapter {
    /// Picks the ports and writes the adapter's settings (warm-up `warmup` samples) into `work`.
    pub fn new(work: &WorkDir, warmup: u64) -> Result<Self> {
        let settings = work.path().join("adapter.toml");
        std::fs::write(&settings, format!("[adapter]\nwarmup = {warmup}\nadapt_between_s = [0.0, inf]\n"))?;
        Ok(Self { adapter_port: free_port()?, sim_port: free_port()?, settings })
    }

    /// Starts the adapter with these flags besides its settings and endpoints.
    pub fn spawn_adapter(&self, bin_dir: &Path, work: &WorkDir, flags: &[&str]) -> Result<Service> {
        let mut args = vec![
            "--config".to_string(),
            self.settings.display().to_string(),
            "--listen".into(),
            endpoint(self.adapter_port),
            "--connect".into(),
            endpoint(self.sim_port),
        ];
        args.extend(flags.iter().map(|f| f.to_string()));
        Service::spawn(bin_dir, work.path(), "adapter", &args)
    }

    /// Starts the simulator with these flags besides its endpoint and its waits.
    pub fn spawn_sim(&self, bin_dir: &Path, work: &WorkDir, flags: &[&str]) -> Result<Service> {
        let mut args = vec!["--listen".to_string(), endpoint(self.sim_port)];
        args.extend(flags.iter().map(|f| f.to_string()));
        // The wait's bound is also that of the adapter taking the last samples.
        args.extend(["--wait-for", "adapter", "--wait-timeout", "60"].map(String::from));
        Service::spawn(bin_dir, work.path(), "sim", &args)
    }
}
