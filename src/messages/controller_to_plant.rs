//! What the controller (`lifelong-mpc`) publishes: one command per plant sample, and its
//! health; and what the simulator in closed loop reports of the commands it received.

use super::adapter_to_subscribers::Rejections;
use super::plant_to_adapter::non_negative_time;
use super::{finite, Message, MessageError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Longest status name accepted.
const MAX_STATUS_CHARS: usize = 64;

/// One command, `lifelong/<plant>/command`, and the answer of `lifelong/<plant>/command/latest`:
/// the manipulated inputs the controller chose in answer to io sample `seq`, for the plant to
/// apply from the next sample on (one sample of computation delay, as in any sampled loop
/// over a network).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct PlantCommand {
    /// Seq of the io sample this command answers; it acts from sample seq + 1.
    pub seq: u64,
    /// Plant time the command acts from (s): the answered sample's time plus τ; finite, >= 0.
    pub t: f64,
    /// The manipulated inputs by the plant's signal names, plant units; at least one, finite.
    #[schemars(length(min = 1))]
    pub inputs: BTreeMap<String, f64>,
    /// Version of the weights the command was solved with (0: the model file's).
    pub version: u64,
    /// Wall-clock time of the controller's step (ms), >= 0.
    pub solve_ms: f64,
    /// How the solve ended: converged, iteration_budget, time_budget, or `failed_<why>` (the
    /// last command then held).
    pub status: String,
    /// The run id of the io sample answered (see `IoSample::run`), if it had one: a plant
    /// restarted since refuses the command.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[doc(hidden)]
pub struct PlantCommandWire {
    seq: u64,
    t: Option<f64>,
    inputs: BTreeMap<String, Option<f64>>,
    version: u64,
    solve_ms: Option<f64>,
    status: String,
    #[serde(default)]
    run: Option<u64>,
}

impl Message for PlantCommand {
    type Wire = PlantCommandWire;

    fn from_wire(w: PlantCommandWire) -> Result<Self, MessageError> {
        let t = non_negative_time(w.t)?;
        if w.inputs.is_empty() {
            return Err(MessageError::Dimension { field: "inputs", expected: 1, found: 0 });
        }
        let mut inputs = BTreeMap::new();
        for (name, value) in w.inputs {
            match value {
                Some(v) if v.is_finite() => inputs.insert(name, v),
                _ => return Err(MessageError::NonFinite { field: format!("inputs.{name}") }),
            };
        }
        let solve_ms = finite("solve_ms", w.solve_ms)?;
        if solve_ms < 0.0 {
            return Err(MessageError::Invalid { field: "solve_ms", reason: "negative".into() });
        }
        let status_ok = !w.status.is_empty()
            && w.status.len() <= MAX_STATUS_CHARS
            && w.status.chars().all(|c| c.is_ascii_lowercase() || c == '_');
        if !status_ok {
            return Err(MessageError::Invalid { field: "status", reason: "not a status name".into() });
        }
        Ok(Self { seq: w.seq, t, inputs, version: w.version, solve_ms, status: w.status, run: w.run })
    }
}

/// Weight messages the controller refused, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WeightsRefusals {
    /// Not JSON, missing or unknown fields, wrong types, another model family.
    pub malformed: u64,
    /// Θ of another length than the model's.
    pub dimension: u64,
    /// NaN or infinite values.
    pub non_finite: u64,
    /// A version not newer than the one in force or waiting.
    pub old: u64,
    /// Not in force at the adapter (`accepted: false`).
    pub not_accepted: u64,
    /// Kept out by the check window: worse on the last samples than the version in force.
    pub worse: u64,
}

/// Controller health, `lifelong/<plant>/mpc/metrics`, published periodically. Flat numbers
/// for plotting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControllerMetrics {
    /// Protocol version of the publisher.
    pub protocol_version: u16,
    /// Seconds since the controller started.
    pub uptime_s: f64,
    /// Messages received on io.
    pub samples_received: u64,
    /// Samples answered by a command.
    pub samples_used: u64,
    /// io samples refused, by reason.
    pub rejected: Rejections,
    /// Messages received on weights (and the answer of weights/latest at start).
    pub weights_received: u64,
    /// Of those, refused, by reason.
    pub weights_refused: WeightsRefusals,
    /// Versions that went into force.
    pub versions_taken: u64,
    /// Version of the weights in force.
    pub version: u64,
    /// Commands published.
    pub commands_published: u64,
    /// Steps whose solve failed and held the last command.
    pub held: u64,
    /// Median step time over the last steps (at most 1000) (ms); null before the first.
    pub solve_ms_median: Option<f64>,
    /// Their 99th percentile (ms); null before the first.
    pub solve_ms_p99: Option<f64>,
    /// Median time from an io sample's arrival to its command's publication, over the last
    /// samples (at most 1000) (ms); null before the first.
    pub latency_ms_median: Option<f64>,
    /// Its 99th percentile (ms); null before the first.
    pub latency_ms_p99: Option<f64>,
    /// Seq of the last sample answered; null before the first.
    pub last_seq: Option<u64>,
}

impl Message for ControllerMetrics {
    type Wire = ControllerMetrics;

    fn from_wire(m: ControllerMetrics) -> Result<Self, MessageError> {
        finite("uptime_s", Some(m.uptime_s))?;
        let optional = [
            ("solve_ms_median", m.solve_ms_median),
            ("solve_ms_p99", m.solve_ms_p99),
            ("latency_ms_median", m.latency_ms_median),
            ("latency_ms_p99", m.latency_ms_p99),
        ];
        for (field, v) in optional {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(MessageError::NonFinite { field: field.into() });
            }
        }
        Ok(m)
    }
}

/// Commands the simulator refused, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandRefusals {
    /// Not JSON, missing or unknown fields, wrong types.
    pub malformed: u64,
    /// Not exactly the manipulated inputs by name.
    pub dimension: u64,
    /// NaN or infinite values.
    pub non_finite: u64,
    /// Answering a sample of another run of the plant, or one not published yet.
    pub other_run: u64,
}

/// The simulator's record of the loop, `lifelong/<plant>/sim/metrics`, published periodically
/// while it takes its manipulated inputs from `command`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LoopMetrics {
    /// Protocol version of the publisher.
    pub protocol_version: u16,
    /// Seconds since the simulator started.
    pub uptime_s: f64,
    /// io samples published.
    pub samples_published: u64,
    /// Messages received on command.
    pub commands_received: u64,
    /// Commands applied (each answering the last sample, in time).
    pub commands_applied: u64,
    /// Commands that came after their sample's deadline, or again for a sample already
    /// answered: dropped.
    pub commands_late: u64,
    /// Samples whose command did not come by the deadline: the last command was held.
    pub commands_missing: u64,
    /// Commands refused, by reason.
    pub commands_refused: CommandRefusals,
    /// Seq of the last io sample published; null before the first.
    pub last_seq: Option<u64>,
}

impl Message for LoopMetrics {
    type Wire = LoopMetrics;

    fn from_wire(m: LoopMetrics) -> Result<Self, MessageError> {
        finite("uptime_s", Some(m.uptime_s))?;
        Ok(m)
    }
}
