//! What the service tests share: service processes that are killed when dropped, free
//! loopback ports, and a Zenoh session configured like the services' (loopback endpoints only,
//! no multicast scouting, no gossip).

#![allow(dead_code)]

use lifelong::messages::{decode, Message, Weights};
use lifelong::topics::{self, PlantId};
pub use services_common::supervisor::Signal;
use services_common::supervisor::{Logs, Supervised};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};
use std::time::{Duration, Instant};
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::Sample;

/// The repository's root, where the shipped files are: these tests belong to the package in
/// `services/`, and the services run from the root as a user runs them.
pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the services' package is in the repository")
}

/// The path of a shipped file.
pub fn shipped(path: &str) -> PathBuf {
    repo().join(path)
}

/// The `lifelong` command, which some of these tests run beside the services. It is a binary of
/// another package (`lifelong-cli`), so cargo names no path for it here; the workspace's build
/// puts it beside the services' binaries.
pub fn cli() -> String {
    let services = Path::new(env!("CARGO_BIN_EXE_lifelong-sim"));
    let path = services.with_file_name(format!("lifelong{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.is_file(),
        "{} is missing: these tests run the CLI too; run them with the workspace's `cargo test` \
         (at the repository's root) or build it first with `cargo build --release -p lifelong-cli`",
        path.display()
    );
    path.display().to_string()
}

/// A port nobody listens on now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// `tcp/127.0.0.1:PORT`.
pub fn ep(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// How long a signalled service may take to exit.
const SIGNALLED_EXIT: Duration = Duration::from_secs(15);
/// How often a port is tried while a service starts to listen.
const LISTEN_POLL: Duration = Duration::from_millis(50);

/// A service process with its log in a file; killed on drop. Its waits block the test's
/// worker thread in place, so the runtime's other workers go on serving the test's sessions.
pub struct Proc {
    pub name: String,
    child: Supervised,
}

impl Proc {
    pub fn spawn(exe: &str, args: &[&str], dir: &Path) -> Proc {
        let name = Path::new(exe).file_name().unwrap().to_string_lossy().into_owned();
        let log = dir.join(format!("{name}-{}.log", next_id()));
        let mut command = Command::new(exe);
        command.args(args).current_dir(repo()).env("RUST_LOG", "info,zenoh=warn");
        let child = Supervised::spawn(name.clone(), command, Logs::stderr(log)).unwrap();
        Proc { name, child }
    }

    pub fn log(&self) -> String {
        self.child.log()
    }

    pub fn running(&mut self) -> bool {
        self.child.try_exit().unwrap().is_none()
    }

    /// Waits for the process to exit by itself.
    pub async fn exit(&mut self, timeout: Duration) -> ExitStatus {
        let exited = tokio::task::block_in_place(|| self.child.wait(timeout));
        exited.unwrap_or_else(|_| panic!("{} did not exit in {timeout:?}; log:\n{}", self.name, self.log()))
    }

    /// Sends a signal and waits for the exit.
    pub async fn signal(&mut self, signal: Signal) -> ExitStatus {
        self.child.signal(signal).unwrap();
        self.exit(SIGNALLED_EXIT).await
    }

    /// SIGTERM, and checks the exit is clean.
    pub async fn stop(&mut self) {
        let status = self.signal(Signal::Terminate).await;
        assert!(status.success(), "{} exited with {status}; log:\n{}", self.name, self.log());
    }

    /// Waits until it listens on `endpoint` (`tcp/HOST:PORT`), as a router must be before
    /// a client session can open.
    pub fn wait_listening(&mut self, endpoint: &str, timeout: Duration) {
        let address = endpoint.trim_start_matches("tcp/").to_string();
        let listening = |_: &Supervised| std::net::TcpStream::connect(&address).is_ok();
        let what = format!("listen on {endpoint}");
        tokio::task::block_in_place(|| self.child.wait_for(timeout, LISTEN_POLL, &what, listening))
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("--- log of {} ---\n{}", self.name, self.log());
        }
    }
}

fn next_id() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

/// A session like the services': `mode`, no listening, connected to `endpoint`.
pub async fn session(mode: &str, endpoint: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", &format!("\"{mode}\"")).unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("scouting/gossip/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("connect/endpoints", &serde_json::to_string(&[endpoint]).unwrap()).unwrap();
    zenoh::open(c).await.unwrap()
}

/// Waits until a liveliness token is alive on `key`.
pub async fn wait_token(session: &zenoh::Session, key: &str, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    loop {
        let replies = session.liveliness().get(key).timeout(Duration::from_millis(300)).await.unwrap();
        while let Ok(reply) = replies.recv_async().await {
            if reply.result().is_ok() {
                return;
            }
        }
        assert!(Instant::now() < deadline, "no liveliness token on {key}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The next `n` messages of a subscriber, decoded.
pub async fn take<M: Message>(
    sub: &zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    n: usize,
    timeout: Duration,
) -> Vec<M> {
    let deadline = tokio::time::Instant::now() + timeout;
    let mut got = Vec::new();
    while got.len() < n {
        let sample = tokio::time::timeout_at(deadline, sub.recv_async())
            .await
            .unwrap_or_else(|_| panic!("{} of {n} messages after {timeout:?}", got.len()))
            .unwrap();
        got.push(decode::<M>(&sample.payload().to_bytes()).unwrap());
    }
    got
}

/// The adapter's answer on `weights/latest`.
pub async fn latest(session: &zenoh::Session, plant: &PlantId) -> Weights {
    for _ in 0..50 {
        let replies =
            session.get(topics::weights_latest_key(plant)).timeout(Duration::from_secs(2)).await.unwrap();
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result() {
                return decode(&sample.payload().to_bytes()).unwrap();
            }
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("no answer from weights/latest");
}
