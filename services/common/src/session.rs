//! A service's Zenoh session: opening and closing it, the publishers and keys it declares, and
//! the time of what it receives.

use anyhow::{anyhow, Result};
use std::time::Duration;
use zenoh::key_expr::KeyExpr;

/// How long closing a session may take before a service gives up on it.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(3);

/// Opens a session.
pub async fn open(config: zenoh::Config) -> Result<zenoh::Session> {
    zenoh::open(config).await.map_err(|e| anyhow!("cannot open the Zenoh session: {e}"))
}

/// Closes a session, bounded in time.
pub async fn close(session: zenoh::Session) {
    match tokio::time::timeout(CLOSE_TIMEOUT, session.close()).await {
        Ok(Ok(())) => {}
        Ok(Err(e)) => tracing::warn!("closing the Zenoh session: {e}"),
        Err(_) => tracing::warn!("closing the Zenoh session took longer than {CLOSE_TIMEOUT:?}"),
    }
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
