//! Child processes that cannot outlive their owner: the services `lifelong demo` and
//! `lifelong bench` start and the integration tests start, all through one type.
//!
//! A [`Supervised`] child has its stderr (and, if asked, its stdout) in a file, so that an
//! error can quote the end of its log. Every wait on it is bounded; it is signalled with
//! `kill(2)` directly, not through a `kill` subprocess that could fail to start; it is reaped
//! once it exits, and killed and reaped when dropped while still running, so that a failed test
//! or an aborted bench leaves no process behind. Children alive now are listed for
//! [`kill_all`], which a Ctrl-C handler calls: an interrupted process runs no destructors.
//!
//! It sits beside the services' other process code because the CLI and the services' tests
//! both link it; it knows nothing of Zenoh, and readiness is whatever condition the caller
//! polls ([`Supervised::wait_for`]).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a wait looks at the child (and at the caller's condition).
pub const POLL: Duration = Duration::from_millis(20);
/// Lines of the log an error quotes.
const TAIL_LINES: usize = 8;

/// Pids of the supervised children not reaped yet. A pid stays listed until its child is
/// reaped, and an unreaped child keeps its pid, so [`kill_all`] never signals a stranger.
static LIVE: Mutex<Vec<u32>> = Mutex::new(Vec::new());

/// Why starting, signalling or waiting for a child failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SupervisorError {
    /// Its log file could not be created.
    #[error("cannot create {}: {source}", path.display())]
    Log { path: PathBuf, source: std::io::Error },
    /// The program could not be started.
    #[error("cannot start {program}: {source}")]
    Spawn { program: String, source: std::io::Error },
    /// `kill(2)` refused the signal.
    #[error("cannot signal {name} (pid {pid}): {source}")]
    Signal { name: String, pid: u32, source: std::io::Error },
    /// Its status could not be read.
    #[error("cannot wait for {name}: {source}")]
    Wait { name: String, source: std::io::Error },
    /// It exited unsuccessfully, or before it was ready.
    #[error("{name} exited with {status}; its log ends:\n{tail}")]
    Exited { name: String, status: ExitStatus, tail: String },
    /// It was still running when the wait for its exit ended.
    #[error("{name} did not finish within {timeout:?}; its log ends:\n{tail}")]
    StillRunning { name: String, timeout: Duration, tail: String },
    /// The condition it was waited for did not come in time.
    #[error("{name} did not {what} within {timeout:?}; its log ends:\n{tail}")]
    NotReady { name: String, what: String, timeout: Duration, tail: String },
}

/// The signals a child is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGTERM: the services finish their files and exit cleanly on it.
    Terminate,
    /// SIGKILL: a crash, as far as the child's peers can tell.
    Kill,
}

impl Signal {
    fn number(self) -> libc::c_int {
        match self {
            Signal::Terminate => libc::SIGTERM,
            Signal::Kill => libc::SIGKILL,
        }
    }
}

/// Where a child's output goes: stderr always into a file, stdout into one or nowhere.
#[derive(Debug, Clone)]
pub struct Logs {
    stderr: PathBuf,
    stdout: Option<PathBuf>,
}

impl Logs {
    /// Stderr into `path`, stdout discarded.
    pub fn stderr(path: impl Into<PathBuf>) -> Self {
        Self { stderr: path.into(), stdout: None }
    }

    /// Stdout kept too, in `path`.
    pub fn with_stdout(self, path: impl Into<PathBuf>) -> Self {
        Self { stdout: Some(path.into()), ..self }
    }
}

/// A running child, killed and reaped if still running when dropped.
#[derive(Debug)]
pub struct Supervised {
    name: String,
    child: Child,
    logs: Logs,
    /// Set once the child is reaped; it is never signalled after.
    status: Option<ExitStatus>,
}

impl Supervised {
    /// Starts `command` (its arguments, directory and environment set by the caller) with
    /// stdin closed and its output as `logs` says; `name` is what errors call it.
    ///
    /// # Errors
    /// [`SupervisorError::Log`] if a log file cannot be created, [`SupervisorError::Spawn`] if
    /// the program does not start.
    pub fn spawn(name: impl Into<String>, mut command: Command, logs: Logs) -> Result<Self, SupervisorError> {
        let create = |path: &Path| {
            File::create(path).map_err(|source| SupervisorError::Log { path: path.to_path_buf(), source })
        };
        let stdout = match &logs.stdout {
            Some(path) => Stdio::from(create(path)?),
            None => Stdio::null(),
        };
        let stderr = create(&logs.stderr)?;
        // Listed before the child exists, so that a Ctrl-C between the two cannot miss it.
        let mut live = LIVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let child = command.stdin(Stdio::null()).stdout(stdout).stderr(stderr).spawn().map_err(|source| {
            SupervisorError::Spawn { program: command.get_program().to_string_lossy().into_owned(), source }
        })?;
        live.push(child.id());
        Ok(Self { name: name.into(), child, logs, status: None })
    }

    /// What errors call it.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Its stderr so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.logs.stderr).unwrap_or_default()
    }

    /// Its stdout so far (empty unless [`Logs::with_stdout`] kept it).
    pub fn stdout(&self) -> String {
        self.logs.stdout.as_ref().and_then(|p| std::fs::read_to_string(p).ok()).unwrap_or_default()
    }

    /// The last lines of its stderr, as errors quote them.
    pub fn log_tail(&self) -> String {
        let log = self.log();
        let lines: Vec<&str> = log.lines().collect();
        lines[lines.len().saturating_sub(TAIL_LINES)..].join("\n")
    }

    /// Its exit status if it has exited (reaping it then), None while it runs.
    ///
    /// # Errors
    /// [`SupervisorError::Wait`] if the status cannot be read.
    pub fn try_exit(&mut self) -> Result<Option<ExitStatus>, SupervisorError> {
        if self.status.is_none() {
            let status = self
                .child
                .try_wait()
                .map_err(|source| SupervisorError::Wait { name: self.name.clone(), source })?;
            if let Some(status) = status {
                self.reaped(status);
            }
        }
        Ok(self.status)
    }

    /// True while it runs.
    pub fn running(&mut self) -> bool {
        matches!(self.try_exit(), Ok(None))
    }

    /// Sends `signal`; nothing once it has been reaped (its pid may belong to another process).
    ///
    /// # Errors
    /// [`SupervisorError::Signal`] if `kill(2)` refuses.
    pub fn signal(&mut self, signal: Signal) -> Result<(), SupervisorError> {
        if self.status.is_some() {
            return Ok(());
        }
        let pid = self.pid();
        let target = libc::pid_t::try_from(pid).map_err(|_| SupervisorError::Signal {
            name: self.name.clone(),
            pid,
            source: std::io::Error::from(std::io::ErrorKind::InvalidInput),
        })?;
        // SAFETY: kill(2) takes plain integers and touches no memory of this process; the pid
        // is that of our own unreaped child, so it cannot have been given to another process.
        if unsafe { libc::kill(target, signal.number()) } == 0 {
            Ok(())
        } else {
            Err(SupervisorError::Signal {
                name: self.name.clone(),
                pid,
                source: std::io::Error::last_os_error(),
            })
        }
    }

    /// Waits at most `timeout` for it to exit by itself, and returns how it exited.
    ///
    /// # Errors
    /// [`SupervisorError::StillRunning`] after `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> Result<ExitStatus, SupervisorError> {
        poll_until(Instant::now() + timeout, POLL, || self.try_exit().map(|s| s.is_some()))?;
        match self.status {
            Some(status) => Ok(status),
            None => {
                Err(SupervisorError::StillRunning { name: self.name.clone(), timeout, tail: self.log_tail() })
            }
        }
    }

    /// Waits at most `timeout` for it to exit by itself, successfully.
    ///
    /// # Errors
    /// [`SupervisorError::Exited`] on an unsuccessful exit, [`SupervisorError::StillRunning`]
    /// after `timeout`.
    pub fn wait_success(&mut self, timeout: Duration) -> Result<(), SupervisorError> {
        let status = self.wait(timeout)?;
        if status.success() {
            Ok(())
        } else {
            Err(self.exited(status))
        }
    }

    /// SIGTERM, then a successful exit within `timeout`.
    ///
    /// # Errors
    /// As [`Supervised::signal`] and [`Supervised::wait_success`].
    pub fn stop(&mut self, timeout: Duration) -> Result<(), SupervisorError> {
        self.signal(Signal::Terminate)?;
        self.wait_success(timeout)
    }

    /// Waits at most `timeout` until `ready` holds of it (its log says so, a port it opens
    /// accepts connections, a peer sees it ...), the condition polled `every` so often (as
    /// often as the condition is cheap: [`POLL`] for most); `what` completes "did not ..." in
    /// the error.
    ///
    /// # Errors
    /// [`SupervisorError::Exited`] if it exits first, [`SupervisorError::NotReady`] after
    /// `timeout`.
    pub fn wait_for(
        &mut self,
        timeout: Duration,
        every: Duration,
        what: &str,
        mut ready: impl FnMut(&Self) -> bool,
    ) -> Result<(), SupervisorError> {
        let held = poll_until(Instant::now() + timeout, every, || {
            if ready(self) {
                return Ok(true);
            }
            match self.try_exit()? {
                Some(status) => Err(self.exited(status)),
                None => Ok(false),
            }
        })?;
        if held {
            Ok(())
        } else {
            Err(SupervisorError::NotReady {
                name: self.name.clone(),
                what: what.to_string(),
                timeout,
                tail: self.log_tail(),
            })
        }
    }

    fn exited(&self, status: ExitStatus) -> SupervisorError {
        SupervisorError::Exited { name: self.name.clone(), status, tail: self.log_tail() }
    }

    fn reaped(&mut self, status: ExitStatus) {
        self.status = Some(status);
        let pid = self.pid();
        LIVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner).retain(|&p| p != pid);
    }
}

impl Drop for Supervised {
    fn drop(&mut self) {
        if self.running() {
            // SIGKILL cannot be caught, so the wait that reaps it ends.
            let _ = self.signal(Signal::Kill);
            if let Ok(status) = self.child.wait() {
                self.reaped(status);
            }
        }
    }
}

/// Sends SIGKILL to every supervised child not reaped yet; for a Ctrl-C handler, which runs
/// no destructors before the process exits.
pub fn kill_all() {
    let live = LIVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for &pid in live.iter() {
        if let Ok(pid) = libc::pid_t::try_from(pid) {
            // SAFETY: as in `Supervised::signal`: integers only, and unreaped children's pids.
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
}

/// Calls `condition` every `every` until it holds (true) or `deadline` passes (false); the
/// condition is called once more at the deadline's passing, never after. An error of the
/// condition ends the wait at once.
///
/// # Errors
/// The condition's.
pub fn poll_until<E>(
    deadline: Instant,
    every: Duration,
    mut condition: impl FnMut() -> Result<bool, E>,
) -> Result<bool, E> {
    loop {
        if condition()? {
            return Ok(true);
        }
        if Instant::now() >= deadline {
            return Ok(false);
        }
        std::thread::sleep(every);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::process::ExitStatusExt;

    fn sleep(seconds: &str, dir: &Path) -> Supervised {
        let mut command = Command::new("sleep");
        command.arg(seconds);
        Supervised::spawn("sleep", command, Logs::stderr(dir.join(format!("sleep-{seconds}.log")))).unwrap()
    }

    fn sh(script: &str, dir: &Path) -> Supervised {
        let mut command = Command::new("sh");
        command.args(["-c", script]);
        let logs = Logs::stderr(dir.join("sh.err")).with_stdout(dir.join("sh.out"));
        Supervised::spawn("sh", command, logs).unwrap()
    }

    fn listed(pid: u32) -> bool {
        LIVE.lock().unwrap().contains(&pid)
    }

    /// True while a process with this pid exists (a zombie included).
    fn exists(pid: u32) -> bool {
        Path::new(&format!("/proc/{pid}")).exists()
    }

    #[test]
    fn a_signalled_child_is_reaped_with_its_signal() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = sleep("30", dir.path());
        assert!(child.running());
        assert!(listed(child.pid()));
        let err = child.wait(Duration::from_millis(100)).unwrap_err();
        assert!(matches!(err, SupervisorError::StillRunning { .. }), "{err}");
        child.signal(Signal::Terminate).unwrap();
        let status = child.wait(Duration::from_secs(10)).unwrap();
        assert_eq!(status.signal(), Some(libc::SIGTERM));
        assert!(!listed(child.pid()) && !exists(child.pid()), "reaped");
        // Once reaped, signals go nowhere.
        child.signal(Signal::Kill).unwrap();
        let err = child.wait_success(Duration::from_secs(1)).unwrap_err();
        assert!(matches!(err, SupervisorError::Exited { .. }), "{err}");
    }

    #[test]
    fn a_clean_exit_is_a_success_and_a_failure_quotes_the_log() {
        let dir = tempfile::tempdir().unwrap();
        sleep("0", dir.path()).wait_success(Duration::from_secs(10)).unwrap();
        let mut failing =
            sh("echo out; for i in 1 2 3 4 5 6 7 8 9 10; do echo line $i >&2; done; exit 3", dir.path());
        let err = failing.wait_success(Duration::from_secs(10)).unwrap_err().to_string();
        assert!(err.starts_with("sh exited with exit status: 3; its log ends:\nline 3\n"), "{err}");
        assert!(err.ends_with("line 10"), "{err}");
        assert_eq!(failing.stdout(), "out\n");
    }

    #[test]
    fn stop_terminates_and_kill_ends_what_ignores_it() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = sleep("30", dir.path());
        // sleep dies of SIGTERM: not a clean exit.
        assert!(matches!(child.stop(Duration::from_secs(10)), Err(SupervisorError::Exited { .. })));
        let mut stubborn = sh("trap '' TERM; echo up; while true; do sleep 0.05; done", dir.path());
        stubborn.wait_for(Duration::from_secs(10), POLL, "start", |c| c.stdout() == "up\n").unwrap();
        stubborn.signal(Signal::Terminate).unwrap();
        assert!(stubborn.wait(Duration::from_millis(300)).is_err(), "TERM is ignored");
        stubborn.signal(Signal::Kill).unwrap();
        assert_eq!(stubborn.wait(Duration::from_secs(10)).unwrap().signal(), Some(libc::SIGKILL));
    }

    #[test]
    fn readiness_fails_on_an_exit_and_at_the_deadline() {
        let dir = tempfile::tempdir().unwrap();
        let mut quick = sh("echo bye >&2; exit 1", dir.path());
        let err =
            quick.wait_for(Duration::from_secs(10), POLL, "say hello", |c| c.stdout().contains("hello"));
        assert!(matches!(err, Err(SupervisorError::Exited { .. })), "{err:?}");
        let mut slow = sleep("30", dir.path());
        let err = slow.wait_for(Duration::from_millis(100), POLL, "say hello", |_| false).unwrap_err();
        assert!(err.to_string().starts_with("sleep did not say hello within 100ms"), "{err}");
    }

    #[test]
    fn a_dropped_child_is_killed_and_reaped() {
        let dir = tempfile::tempdir().unwrap();
        let child = sleep("30", dir.path());
        let pid = child.pid();
        assert!(exists(pid));
        drop(child);
        assert!(!exists(pid), "killed and reaped");
        assert!(!listed(pid));
    }

    #[test]
    fn a_missing_program_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let err = Supervised::spawn(
            "none",
            Command::new("/nonexistent/program"),
            Logs::stderr(dir.path().join("n")),
        )
        .unwrap_err();
        assert!(err.to_string().starts_with("cannot start /nonexistent/program"), "{err}");
    }

    #[test]
    fn polling_stops_at_the_condition_or_the_deadline() {
        let mut calls = 0;
        let held = poll_until(Instant::now() + Duration::from_secs(10), Duration::from_millis(1), || {
            calls += 1;
            Ok::<_, ()>(calls == 3)
        });
        assert_eq!((held, calls), (Ok(true), 3));
        let start = Instant::now();
        assert_eq!(
            poll_until(start + Duration::from_millis(50), Duration::from_millis(5), || Ok::<_, ()>(false)),
            Ok(false)
        );
        assert!(start.elapsed() >= Duration::from_millis(50));
        assert_eq!(poll_until(start, Duration::from_millis(5), || Err::<bool, _>("failed")), Err("failed"));
    }
}
