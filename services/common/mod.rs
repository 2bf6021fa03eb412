//! What every service binary shares: the Zenoh connection flags and the config they make,
//! logging, the shutdown signal, liveliness waits and atomic files. Only the binaries compile
//! this module, so the library stays free of Zenoh.

#![allow(dead_code)] // each binary uses a different part

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::sync::watch;
use zenoh::key_expr::KeyExpr;

/// How long closing a session may take before a service gives up on it.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(3);

/// Zenoh's session modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Mode {
    /// Talks to the peers it connects to or that connect to it (the default).
    Peer,
    /// Talks only through the router it connects to.
    Client,
    /// A router: clients meet through it (see the README's router topology).
    Router,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
            Mode::Router => "router",
        }
    }
}

/// The Zenoh flags of every service (zenoh's `CommonArgs`).
#[derive(Debug, Clone, Args)]
pub struct ZenohArgs {
    /// A Zenoh config file (JSON5). When given it is the whole Zenoh config: --mode, --listen
    /// and --connect are ignored.
    #[arg(long, value_name = "FILE.json5")]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh mode.
    #[arg(long, value_enum, default_value_t = Mode::Peer)]
    pub mode: Mode,
    /// Endpoints to listen on, comma-separated (e.g. tcp/127.0.0.1:7447); "" for none.
    /// Default: the service's own port in peer and router mode, none in client mode.
    #[arg(long, value_delimiter = ',', value_name = "ENDPOINT,...")]
    pub listen: Option<Vec<String>>,
    /// Endpoints to connect to, comma-separated; "" for none. Default: the service's peers.
    #[arg(long, value_delimiter = ',', value_name = "ENDPOINT,...")]
    pub connect: Option<Vec<String>>,
}

fn endpoints(given: &Option<Vec<String>>, default: &[&str]) -> Vec<String> {
    match given {
        Some(list) => list.iter().map(|e| e.trim().to_string()).filter(|e| !e.is_empty()).collect(),
        None => default.iter().map(|e| e.to_string()).collect(),
    }
}

/// The Zenoh config of a service: the `--zenoh-config` file if given; otherwise the mode,
/// endpoints (the service's defaults unless given), multicast scouting and gossip off (a
/// session then opens no UDP socket and meets only the endpoints named), and timestamps on
/// (the recorder's log times).
pub fn zenoh_config(
    args: &ZenohArgs,
    default_listen: &[&str],
    default_connect: &[&str],
) -> Result<zenoh::Config> {
    if let Some(path) = &args.zenoh_config {
        return zenoh::Config::from_file(path)
            .map_err(|e| anyhow!("cannot read the Zenoh config {}: {e}", path.display()));
    }
    let listen = endpoints(&args.listen, if args.mode == Mode::Client { &[] } else { default_listen });
    let connect = endpoints(&args.connect, default_connect);
    if args.mode == Mode::Client && connect.is_empty() {
        bail!("client mode needs a router to --connect to");
    }
    let mut config = zenoh::Config::default();
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let entries = [
        ("mode", format!("\"{}\"", args.mode.as_str())),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        ("timestamping/enabled", "true".into()),
        ("listen/endpoints", json(&listen)),
        ("connect/endpoints", json(&connect)),
    ];
    for (key, value) in entries {
        config.insert_json5(key, &value).map_err(|e| anyhow!("zenoh config {key} = {value}: {e}"))?;
    }
    Ok(config)
}

/// Opens a session, saying where it listens and what it connects to.
pub async fn open(config: zenoh::Config) -> Result<zenoh::Session> {
    zenoh::open(config).await.map_err(|e| anyhow!("cannot open the Zenoh session: {e}"))
}

/// A publisher on a key declared to the network first, with congestion control Block: its
/// samples then travel with the key's numeric id, and a receiver routes them without parsing
/// and matching the key string against every resource it knows (which, with thousands of
/// plants, costs more than the samples' own handling).
pub async fn declare_blocking_publisher(
    session: &zenoh::Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>> {
    let declared = session.declare_keyexpr(key.clone()).await.map_err(|e| anyhow!("key {key}: {e}"))?;
    session
        .declare_publisher(declared)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .map_err(|e| anyhow!("publisher {key}: {e}"))
}

/// Declares a key this session receives samples on. Zenoh routes an incoming sample whose key
/// is declared in the session by a cached route; an undeclared key is matched against every
/// key the session knows, sample after sample, which with a fleet's thousands of keys costs
/// more than the work the samples are for.
pub async fn declare_incoming_key(session: &zenoh::Session, key: String) -> Result<KeyExpr<'static>> {
    session.declare_keyexpr(key.clone()).await.map_err(|e| anyhow!("key {key}: {e}"))
}

/// Closes a session, bounded in time.
pub async fn close(session: zenoh::Session) {
    match tokio::time::timeout(CLOSE_TIMEOUT, session.close()).await {
        Ok(Ok(())) => {}
        Ok(Err(e)) => tracing::warn!("closing the Zenoh session: {e}"),
        Err(_) => tracing::warn!("closing the Zenoh session took longer than {CLOSE_TIMEOUT:?}"),
    }
}

/// What every service does first, before any thread: caps malloc's arenas, then logging.
///
/// glibc gives each thread that meets contention its own arena, up to 8 per core, and keeps
/// what each one freed; with Zenoh's, tokio's and the workers' threads allocating in turn, a
/// service's resident size then creeps up for hours without any leak (+3 to +7 % from 10^5 to 10^6
/// samples in the soak; +1.4 % with two arenas). `MALLOC_ARENA_MAX` in the environment wins.
pub fn start() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if std::env::var_os("MALLOC_ARENA_MAX").is_none() {
        // SAFETY: mallopt only sets a tunable of the allocator; it is called before any thread.
        unsafe {
            libc::mallopt(libc::M_ARENA_MAX, MALLOC_ARENAS);
        }
    }
    init_logging();
}

/// The malloc arenas a service uses (see [`start`]).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MALLOC_ARENAS: libc::c_int = 2;

/// Runs a service's future on a multi-thread runtime; its exit status as in [`exit_code`].
pub fn serve(service: impl std::future::Future<Output = Result<()>>) -> std::process::ExitCode {
    match tokio::runtime::Builder::new_multi_thread().enable_all().build() {
        Ok(runtime) => exit_code(runtime.block_on(service)),
        Err(e) => exit_code(Err(anyhow!("cannot start the async runtime: {e}"))),
    }
}

/// Logs to stderr, filtered by `RUST_LOG` (default: info, zenoh's own at warn, less its
/// notices about gossip and scouting being off, which is how these services run).
fn init_logging() {
    const DEFAULT: &str =
        "info,zenoh=warn,zenoh::net::routing::hat=error,zenoh::net::runtime::orchestrator=error";
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT));
    // Colours only on a terminal: log files and CI output stay plain text.
    let colour = std::io::IsTerminal::is_terminal(&std::io::stderr());
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_ansi(colour).init();
}

/// Set once SIGINT or SIGTERM arrives.
#[derive(Debug, Clone)]
pub struct Shutdown(watch::Receiver<bool>);

impl Shutdown {
    /// Starts listening for SIGINT and SIGTERM.
    pub fn on_signals() -> Self {
        let (tx, rx) = watch::channel(false);
        tokio::spawn(async move {
            wait_for_signal().await;
            tracing::info!("shutting down");
            let _ = tx.send(true);
        });
        Self(rx)
    }

    /// True once a signal came.
    pub fn requested(&self) -> bool {
        *self.0.borrow()
    }

    /// Resolves when a signal comes.
    pub async fn wait(&mut self) {
        let _ = self.0.wait_for(|stop| *stop).await;
    }
}

async fn wait_for_signal() {
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(e) => {
                tracing::warn!("cannot listen for SIGTERM: {e}");
                std::future::pending::<()>().await;
            }
        }
    };
    tokio::select! {
        r = tokio::signal::ctrl_c() => {
            if let Err(e) = r {
                tracing::warn!("cannot listen for SIGINT: {e}");
                std::future::pending::<()>().await;
            }
        }
        () = terminate => {}
    }
}

/// Waits until a liveliness token is seen on each of `keys` (one query for every token of
/// every plant, every 100 ms, so a fleet of thousands waits no longer than one plant), for at
/// most `timeout`; stops early (Ok) on shutdown.
pub async fn wait_for_tokens(
    session: &zenoh::Session,
    keys: &[String],
    timeout: Duration,
    shutdown: &Shutdown,
) -> Result<()> {
    let deadline = tokio::time::Instant::now() + timeout;
    let mut missing: std::collections::BTreeSet<&str> = keys.iter().map(String::as_str).collect();
    let every_token = format!("{}/*/alive/*", lifelong::topics::ROOT);
    while !missing.is_empty() {
        if shutdown.requested() {
            return Ok(());
        }
        // Replies go into an unbounded channel: the local tokens answer while the query is
        // being sent, and a bounded handler full of them would block the query forever.
        let (tx, mut replies) = tokio::sync::mpsc::unbounded_channel();
        session
            .liveliness()
            .get(every_token.as_str())
            .callback(move |reply| {
                let _ = tx.send(reply);
            })
            .timeout(Duration::from_millis(300))
            .await
            .map_err(|e| anyhow!("liveliness query {every_token}: {e}"))?;
        while let Some(reply) = replies.recv().await {
            if let Ok(sample) = reply.result() {
                if missing.remove(sample.key_expr().as_str()) && keys.len() <= 4 {
                    tracing::info!("{} is alive", sample.key_expr());
                }
            }
        }
        if !missing.is_empty() {
            if tokio::time::Instant::now() >= deadline {
                let some: Vec<&&str> = missing.iter().take(5).collect();
                bail!("gave up after {timeout:?} waiting for {} token(s): {some:?}...", missing.len());
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
    if keys.len() > 4 {
        tracing::info!("all {} awaited tokens are alive", keys.len());
    }
    Ok(())
}

/// Waits until the session is connected to at least `expected` peers or routers, for at most
/// `timeout` (then goes on with a warning: a peer keeps retrying its connects). A service
/// declares its liveliness token after this, so that whoever sees the token can count on the
/// service hearing the endpoints it was told to connect to.
pub async fn wait_connected(session: &zenoh::Session, expected: usize, timeout: Duration) {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let info = session.info();
        let connected = info.peers_zid().await.count() + info.routers_zid().await.count();
        if connected >= expected {
            return;
        }
        if tokio::time::Instant::now() >= deadline {
            tracing::warn!("connected to {connected} of {expected} endpoints after {timeout:?}; going on");
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// The number of endpoints a session was told to connect to (0 with a --zenoh-config file,
/// whose topology is its own).
pub fn connect_count(args: &ZenohArgs, default_connect: &[&str]) -> usize {
    if args.zenoh_config.is_some() {
        0
    } else {
        endpoints(&args.connect, default_connect).len()
    }
}

/// After the awaited tokens are seen: waits until one of `publishers` has a matching
/// subscriber, then a short grace. A token can be seen (by query) slightly before the
/// subscriber its service declared first has reached this session; a sample put in between
/// would go nowhere.
pub async fn wait_for_subscribers(
    publishers: &[&zenoh::pubsub::Publisher<'_>],
    timeout: Duration,
) -> Result<()> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        for p in publishers {
            if p.matching_status().await.map_err(|e| anyhow!("matching status: {e}"))?.matching() {
                tokio::time::sleep(Duration::from_millis(250)).await;
                return Ok(());
            }
        }
        if tokio::time::Instant::now() >= deadline {
            bail!("no subscriber after {timeout:?}");
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Log time of a sample: its Zenoh timestamp in ns since the UNIX epoch, or now.
pub fn log_time_ns(sample: &zenoh::sample::Sample) -> u64 {
    match sample.timestamp() {
        Some(ts) => ts.get_time().as_nanos(),
        None => now_ns(),
    }
}

/// Now in ns since the UNIX epoch.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// Writes `contents` to `path` so that it is either the old or the new file after a crash: a
/// temporary sibling, fsync, rename, fsync of the directory.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    write_atomic_synced(path, contents, true)
}

/// [`write_atomic`], with the fsyncs only if `sync`: without them the file still survives the
/// process being killed (the kernel has it), not a power loss, and costs far less.
pub fn write_atomic_synced(path: &Path, contents: &[u8], sync: bool) -> Result<()> {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".tmp-{}", std::process::id()));
    let tmp = path.with_file_name(name);
    let result = (|| -> Result<()> {
        let mut f =
            std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(contents).with_context(|| format!("cannot write {}", tmp.display()))?;
        if sync {
            f.sync_all().with_context(|| format!("cannot sync {}", tmp.display()))?;
        }
        std::fs::rename(&tmp, path)
            .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))?;
        if let Some(dir) = path.parent().filter(|p| sync && !p.as_os_str().is_empty()) {
            // Makes the rename itself durable.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Reads a text file, naming it in the error.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

/// Parses the command line of a service whose settings file holds its flags by name: each
/// `key = value` of the `--config FILE.toml` becomes `--key value` ahead of the command line, so
/// a flag given there wins (the `Args` set `args_override_self`). Arrays become comma-separated
/// lists, `true` a bare flag. An unknown key is refused as an unknown flag would be. The file
/// read is logged, so call this after [`start`].
pub fn parse_with_config<A: clap::Parser>() -> A {
    let argv: Vec<String> = std::env::args().collect();
    let path = argv
        .windows(2)
        .find(|w| w[0] == "--config")
        .map(|w| w[1].clone())
        .or_else(|| argv.iter().find_map(|a| a.strip_prefix("--config=").map(String::from)));
    let Some(path) = path else { return A::parse() };
    tracing::info!("settings from {path}");
    let table: toml::Table = match std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|text| toml::from_str(&text).map_err(|e| e.to_string()))
    {
        Ok(table) => table,
        Err(e) => {
            eprintln!("error: {path}: {e}");
            std::process::exit(2);
        }
    };
    let mut full = vec![argv[0].clone()];
    for (key, value) in table {
        let flag = format!("--{}", key.replace('_', "-"));
        match value {
            toml::Value::Boolean(true) => full.push(flag),
            toml::Value::Boolean(false) => {}
            toml::Value::String(s) => full.extend([flag, s]),
            toml::Value::Array(items) => {
                let list: Vec<String> = items
                    .iter()
                    .map(|v| v.as_str().map(String::from).unwrap_or_else(|| v.to_string()))
                    .collect();
                full.extend([flag, list.join(",")]);
            }
            other => full.extend([flag, other.to_string()]),
        }
    }
    full.extend(argv.into_iter().skip(1));
    A::parse_from(full)
}

/// A service's exit status: 0 when `run` returned, 1 (with the error and its causes logged)
/// when it failed.
pub fn exit_code(result: Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
