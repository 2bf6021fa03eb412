//! The logger of every service: stderr, filtered by `RUST_LOG`.

/// The filter without `RUST_LOG`: info, zenoh's own at warn, less its notices about gossip and
/// scouting being off, which is how these services run.
const DEFAULT_FILTER: &str =
    "info,zenoh=warn,zenoh::net::routing::hat=error,zenoh::net::runtime::orchestrator=error";

/// Logs to stderr, filtered by `RUST_LOG` (default: [`DEFAULT_FILTER`]).
pub fn init() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT_FILTER));
    // Colours only on a terminal: log files and CI output stay plain text.
    let colour = std::io::IsTerminal::is_terminal(&std::io::stderr());
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_ansi(colour).init();
}
