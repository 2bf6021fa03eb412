//! What an adapter process says about the whole fleet it serves, `lifelong/<adapter>/fleet`:
//! how many plants, how far behind, and how long a closed window waits for its update.

use super::{Message, MessageError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// An adapter process's status, published periodically beside the plants' own metrics. Flat
/// numbers, so every field plots directly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FleetStatus {
    /// [`super::PROTOCOL_VERSION`] of the publisher.
    pub protocol_version: u16,
    /// The adapter's name (the key's second chunk).
    pub adapter: String,
    /// The plants it serves, as a pattern (`reactor2-*`).
    pub plants_pattern: String,
    /// Seconds since the adapter started.
    pub uptime_s: f64,
    /// Worker threads solving windows.
    pub workers: u64,
    /// Plants with an adapter state.
    pub plants: u64,
    /// Plants whose state could not be made (a checkpoint that does not fit, say): their
    /// samples are ignored.
    pub plants_refused: u64,
    /// Payloads received on io, every plant.
    pub samples_received: u64,
    /// Samples waiting for a worker now, every plant.
    pub backlog: u64,
    /// Windows solved since the start.
    pub windows_solved: u64,
    /// Weight messages published since the start.
    pub weights_published: u64,
    /// Time from the arrival of a window's last sample to its update being ready, over the
    /// last windows (at most 10 000), median (ms); null before the first window.
    pub window_latency_ms_median: Option<f64>,
    /// The same, 99th percentile (ms).
    pub window_latency_ms_p99: Option<f64>,
    /// The same, largest (ms).
    pub window_latency_ms_max: Option<f64>,
}

impl Message for FleetStatus {
    type Wire = FleetStatus;

    fn from_wire(m: FleetStatus) -> Result<Self, MessageError> {
        super::finite("uptime_s", Some(m.uptime_s))?;
        let latencies = [
            ("window_latency_ms_median", m.window_latency_ms_median),
            ("window_latency_ms_p99", m.window_latency_ms_p99),
            ("window_latency_ms_max", m.window_latency_ms_max),
        ];
        for (field, v) in latencies {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(MessageError::NonFinite { field: field.into() });
            }
        }
        Ok(m)
    }
}
