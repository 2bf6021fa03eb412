//! The latest message on one key, kept by a Zenoh session of the bench connected to a service:
//! how a section follows the adapter it runs (its metrics, its fleet status).

use super::procs::peer_config;
use anyhow::{anyhow, Result};
use lifelong::messages::{decode, Message};
use services_common::session::{close, open};
use std::sync::{Arc, Mutex};

/// A session and its subscriber, with the last message that decoded.
pub struct Latest<M> {
    runtime: tokio::runtime::Runtime,
    session: zenoh::Session,
    subscriber: zenoh::pubsub::Subscriber<()>,
    value: Arc<Mutex<Option<M>>>,
}

impl<M: Message + Clone + Send + 'static> Latest<M> {
    /// Connects to the service listening on `port` and subscribes to `key`.
    pub fn subscribe(port: u16, key: String) -> Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
        let value: Arc<Mutex<Option<M>>> = Arc::default();
        let keep = Arc::clone(&value);
        let (session, subscriber) = runtime.block_on(async {
            let session = open(peer_config(port)?).await?;
            let subscriber = session
                .declare_subscriber(key.clone())
                .callback(move |sample| {
                    if let Ok(m) = decode::<M>(&sample.payload().to_bytes()) {
                        *keep.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(m);
                    }
                })
                .await
                .map_err(|e| anyhow!("subscriber {key}: {e}"))?;
            anyhow::Ok((session, subscriber))
        })?;
        Ok(Self { runtime, session, subscriber, value })
    }

    /// The last message received, if any.
    pub fn get(&self) -> Option<M> {
        self.value.lock().unwrap_or_else(std::sync::PoisonError::into_inner).clone()
    }

    /// Undeclares the subscriber and closes the session.
    pub fn close(self) {
        let Self { runtime, session, subscriber, .. } = self;
        runtime.block_on(async {
            let _ = subscriber.undeclare().await;
            close(session).await;
        });
    }
}

/// A numeric field of /proc/PID/status (`VmRSS:` in KiB, `Threads:`, ...).
pub fn proc_status_field(pid: u32, field: &str) -> Result<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))?;
    status
        .lines()
        .find_map(|l| l.strip_prefix(field))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .ok_or_else(|| anyhow!("no {field} in /proc/{pid}/status"))
}
