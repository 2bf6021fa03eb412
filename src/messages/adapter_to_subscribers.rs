//! What the adapter publishes: each weight update (and the current weights on query), and its
//! health.

use super::plant_to_adapter::non_negative_time;
use super::{finite, finite_values, Message, MessageError, RejectReason};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Families a weights message may name.
const FAMILIES: [&str; 4] = ["lstm", "gru", "nnarx", "esn"];

/// One weight update, `lifelong/<plant>/weights`, and the answer of the
/// `lifelong/<plant>/weights/latest` queryable. Version 0 is the model file's weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// Number of the update, from 1; versions continue across adapter restarts.
    pub version: u64,
    /// Seq of the window's last sample (0 for version 0).
    pub seq_end: u64,
    /// Plant time of that sample (s).
    pub t: f64,
    /// Model family: lstm, gru, nnarx or esn.
    pub model: String,
    /// Θ in force after the update (the previous Θ if the update was refused); finite.
    pub theta: Vec<f64>,
    /// Window cost at the previous weights; null if it could not be computed.
    pub cost_before: Option<f64>,
    /// Window cost at the weights in force; null if it could not be computed.
    pub cost_after: Option<f64>,
    /// Solver iterations.
    pub iterations: u64,
    /// Why the solver stopped; null for version 0.
    pub termination: Option<Termination>,
    /// The window's time (ms): its solve, with the gate's verdict or probation's scoring and
    /// state updates (wall clock: the one field that differs between identical runs).
    pub solve_ms: f64,
    /// False when no new weights went into force (no decrease, the stability guard, the
    /// validation gate, or probation while no trial has won): `theta` is then the weights in
    /// force before the window.
    pub accepted: bool,
    /// True when the stability guard shrank or refused the step.
    pub guarded: bool,
    /// Weights solved but kept out of force: under probation (the default), its line, the
    /// weights that follow the plant until a trial of them predicts the windows after it
    /// significantly better than `theta`; under the validation gate, an update that fit its
    /// window but predicted the recent windows worse than `theta`. Absent when the update
    /// went into force. Finite. A controller predicts with `theta`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub candidate: Option<Vec<f64>>,
}

/// Why the solver of an update stopped, as the weights message tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
#[schemars(rename = "TerminationReason")]
pub enum Termination {
    /// The cost stopped decreasing by more than the cost tolerance.
    CostConverged,
    /// The step became shorter than the step tolerance.
    StepConverged,
    /// The gradient vanished.
    GradientConverged,
    /// The iteration budget ran out.
    MaxIterations,
    /// The time budget ran out.
    Timeout,
    /// No step could lower the cost (every damping tried failed).
    NoProgress,
    /// Solved exactly in one step (the ESN's linear readout).
    ClosedForm,
}

/// Wire form of [`Weights`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[doc(hidden)]
pub struct WeightsWire {
    version: u64,
    seq_end: u64,
    t: Option<f64>,
    model: String,
    theta: Vec<Option<f64>>,
    cost_before: Option<f64>,
    cost_after: Option<f64>,
    iterations: u64,
    termination: Option<Termination>,
    solve_ms: Option<f64>,
    accepted: bool,
    guarded: bool,
    #[serde(default)]
    candidate: Option<Vec<Option<f64>>>,
}

impl Message for Weights {
    type Wire = WeightsWire;
    const MAX_BYTES: usize = super::MAX_WEIGHTS_BYTES;

    fn from_wire(w: WeightsWire) -> Result<Self, MessageError> {
        let t = non_negative_time(w.t)?;
        if !FAMILIES.contains(&w.model.as_str()) {
            return Err(MessageError::Invalid {
                field: "model",
                reason: format!("unknown family '{}' (known: lstm, gru, nnarx, esn)", w.model),
            });
        }
        if w.theta.is_empty() {
            return Err(MessageError::Invalid { field: "theta", reason: "no weights".into() });
        }
        let theta = finite_values("theta", &w.theta, None)?;
        let candidate =
            w.candidate.as_deref().map(|c| finite_values("candidate", c, Some(theta.len()))).transpose()?;
        let solve_ms = finite("solve_ms", w.solve_ms)?;
        if solve_ms < 0.0 {
            return Err(MessageError::Invalid { field: "solve_ms", reason: "negative".into() });
        }
        Ok(Self {
            version: w.version,
            seq_end: w.seq_end,
            t,
            model: w.model,
            theta,
            // A cost that is not finite means "not computed" and travels as null.
            cost_before: w.cost_before.filter(|c| c.is_finite()),
            cost_after: w.cost_after.filter(|c| c.is_finite()),
            iterations: w.iterations,
            termination: w.termination,
            solve_ms,
            accepted: w.accepted,
            guarded: w.guarded,
            candidate,
        })
    }
}

/// Samples refused, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Rejections {
    /// Not JSON, missing or unknown fields, wrong types.
    pub malformed: u64,
    /// Arrays of the wrong length.
    pub dimension: u64,
    /// NaN or infinite values.
    pub non_finite: u64,
    /// The same seq as the previous sample.
    pub duplicate: u64,
    /// A seq lower than the previous sample's.
    pub out_of_order: u64,
}

impl Rejections {
    /// Counts one message refused for `reason`.
    pub fn count(&mut self, reason: RejectReason) {
        match reason {
            RejectReason::Malformed => self.malformed += 1,
            RejectReason::Dimension => self.dimension += 1,
            RejectReason::NonFinite => self.non_finite += 1,
            RejectReason::Duplicate => self.duplicate += 1,
            RejectReason::OutOfOrder => self.out_of_order += 1,
        }
    }
}

impl Rejections {
    /// All refused samples.
    pub fn total(&self) -> u64 {
        self.malformed + self.dimension + self.non_finite + self.duplicate + self.out_of_order
    }
}

/// Adapter health, `lifelong/<plant>/metrics`, published periodically. Flat numbers, so that
/// every field plots directly in Foxglove.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Metrics {
    /// [`super::PROTOCOL_VERSION`] of the publisher.
    pub protocol_version: u16,
    /// Seconds since the adapter started.
    pub uptime_s: f64,
    /// Messages received on io.
    pub samples_received: u64,
    /// Samples the adapter used.
    pub samples_used: u64,
    /// Samples refused, by reason.
    pub rejected: Rejections,
    /// Gaps in seq, each of which reset the window.
    pub gaps: u64,
    /// Windows solved (since the adapter started, checkpoint included).
    pub windows_solved: u64,
    /// Updates whose solution was refused.
    pub updates_refused: u64,
    /// Of those, the updates the validation gate kept out of force, published as candidates.
    #[serde(default)]
    pub updates_gated: u64,
    /// Weight messages published.
    pub weights_published: u64,
    /// Solve time of the last window (ms); null before the first.
    pub last_solve_ms: Option<f64>,
    /// Median solve time over the last windows (at most 100) (ms); null before the first.
    pub median_solve_ms: Option<f64>,
    /// Version of the weights in force.
    pub version: u64,
    /// Seq of the last sample used; null before the first.
    pub last_seq: Option<u64>,
}

impl Message for Metrics {
    type Wire = Metrics;

    fn from_wire(m: Metrics) -> Result<Self, MessageError> {
        finite("uptime_s", Some(m.uptime_s))?;
        for (field, v) in [("last_solve_ms", m.last_solve_ms), ("median_solve_ms", m.median_solve_ms)] {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(MessageError::NonFinite { field: field.into() });
            }
        }
        Ok(m)
    }
}
