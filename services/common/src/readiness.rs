//! Waiting until the other side is there: liveliness tokens seen, connections made, subscribers
//! matched. A service starts publishing only after these, since a sample put before its
//! receiver is heard goes nowhere.

use crate::shutdown::Shutdown;
use anyhow::{anyhow, bail, Result};
use std::collections::BTreeSet;
use std::time::Duration;

/// Waits until a liveliness token is seen on each of `keys`, for at most `timeout`; stops early
/// (Ok) on shutdown. It subscribes to each of `queries`, key expressions that together cover the
/// keys (one for every plant of a service, say), with history: the tokens already there arrive
/// at once and later ones as they are declared. A liveliness *query* instead, repeated until
/// every token answers, costs Zenoh's routing a match against every token it knows per query,
/// which at 10 000 plants took minutes; the subscriber costs one pass.
pub async fn wait_for_tokens(
    session: &zenoh::Session,
    queries: &[String],
    keys: &[String],
    timeout: Duration,
    shutdown: &Shutdown,
) -> Result<()> {
    let deadline = tokio::time::Instant::now() + timeout;
    let mut missing: BTreeSet<&str> = keys.iter().map(String::as_str).collect();
    // The callbacks send into an unbounded channel: the local tokens arrive while the
    // subscriber is being declared, and a bounded one full of them would block it.
    let (tx, mut seen) = tokio::sync::mpsc::unbounded_channel::<String>();
    let mut subscribers = Vec::with_capacity(queries.len());
    for query in queries {
        let tx = tx.clone();
        let subscriber = session
            .liveliness()
            .declare_subscriber(query.as_str())
            .history(true)
            .callback(move |sample| {
                if sample.kind() == zenoh::sample::SampleKind::Put {
                    let _ = tx.send(sample.key_expr().as_str().to_owned());
                }
            })
            .await
            .map_err(|e| anyhow!("liveliness subscriber {query}: {e}"))?;
        subscribers.push(subscriber);
    }
    drop(tx);
    while !missing.is_empty() {
        if shutdown.requested() {
            return Ok(());
        }
        let now = tokio::time::Instant::now();
        if now >= deadline {
            let some: Vec<&&str> = missing.iter().take(5).collect();
            bail!("gave up after {timeout:?} waiting for {} token(s): {some:?}...", missing.len());
        }
        // Woken at least every 100 ms to look at the shutdown and the deadline.
        let wake = deadline.min(now + Duration::from_millis(100));
        if let Ok(Some(key)) = tokio::time::timeout_at(wake, seen.recv()).await {
            if missing.remove(key.as_str()) && keys.len() <= 4 {
                tracing::info!("{key} is alive");
            }
        }
    }
    drop(subscribers);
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
