//! The service processes a command starts (the bench's sections, the demo): found beside this
//! executable and supervised (their stderr in a log that errors quote, killed when dropped or
//! on Ctrl-C, so that no run leaves one behind); how a session of this process reaches them;
//! and the bounded waits of the sections.

use anyhow::{anyhow, bail, Context, Result};
use services_common::supervisor::{self, Logs, Supervised};
use services_common::zenoh_config::{zenoh_config, Mode, ZenohArgs};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Scratch directories in use, removed by the Ctrl-C handler too.
static SCRATCH: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// On Ctrl-C, kills the running services (an interrupted process runs no destructors, and a
/// recorder left behind would record forever), removes the scratch directories and exits with
/// status 130.
pub fn kill_services_on_interrupt() -> Result<()> {
    ctrlc::set_handler(|| {
        supervisor::kill_all();
        for dir in SCRATCH.lock().map(|d| d.clone()).unwrap_or_default() {
            let _ = std::fs::remove_dir_all(dir);
        }
        eprintln!("interrupted");
        std::process::exit(130);
    })
    .context("cannot install the Ctrl-C handler")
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

/// A peer that connects to the service on `port` and listens nowhere (loopback only, no
/// scouting, timestamps on: what every service's config has).
pub fn peer_config(port: u16) -> Result<zenoh::Config> {
    zenoh_config(
        &ZenohArgs {
            zenoh_config: None,
            mode: Mode::Peer,
            listen: Some(vec![]),
            connect: Some(vec![endpoint(port)]),
        },
        &[],
        &[],
    )
}

/// Starts `lifelong-<name>` from `bin_dir` with `args`, its stderr into `<work>/<name>.log`.
pub fn spawn_service(bin_dir: &Path, work: &Path, name: &str, args: &[String]) -> Result<Supervised> {
    let exe = bin_dir.join(format!("lifelong-{name}"));
    if !exe.exists() {
        bail!(
            "{} not found: the services are started from beside lifelong (run cargo build --release)",
            exe.display()
        );
    }
    let mut command = Command::new(&exe);
    command.args(args);
    let logs = Logs::stderr(work.join(format!("{name}.log")));
    Ok(Supervised::spawn(format!("lifelong-{name}"), command, logs)?)
}

/// Calls `condition` every `every` until it holds; fails with `timed_out()` once `deadline`
/// has passed, and with the condition's error at once.
pub fn wait_until(
    deadline: Instant,
    every: Duration,
    timed_out: impl FnOnce() -> String,
    condition: impl FnMut() -> Result<bool>,
) -> Result<()> {
    if supervisor::poll_until(deadline, every, condition)? {
        Ok(())
    } else {
        Err(anyhow!(timed_out()))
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
    pub fn spawn_adapter(&self, bin_dir: &Path, work: &WorkDir, flags: &[&str]) -> Result<Supervised> {
        let mut args = vec![
            "--config".to_string(),
            self.settings.display().to_string(),
            "--listen".into(),
            endpoint(self.adapter_port),
            "--connect".into(),
            endpoint(self.sim_port),
        ];
        args.extend(flags.iter().map(|f| f.to_string()));
        spawn_service(bin_dir, work.path(), "adapter", &args)
    }

    /// Starts the simulator with these flags besides its endpoint and its waits.
    pub fn spawn_sim(&self, bin_dir: &Path, work: &WorkDir, flags: &[&str]) -> Result<Supervised> {
        self.spawn_sim_waiting(bin_dir, work, flags, Duration::from_secs(60))
    }

    /// The same, waiting at most `wait` for the adapter's tokens and for it to take the last
    /// samples.
    pub fn spawn_sim_waiting(
        &self,
        bin_dir: &Path,
        work: &WorkDir,
        flags: &[&str],
        wait: Duration,
    ) -> Result<Supervised> {
        let mut args = vec!["--listen".to_string(), endpoint(self.sim_port)];
        args.extend(flags.iter().map(|f| f.to_string()));
        let wait = wait.as_secs_f64().to_string();
        args.extend(["--wait-for", "adapter", "--wait-timeout", &wait].map(String::from));
        spawn_service(bin_dir, work.path(), "sim", &args)
    }
}
