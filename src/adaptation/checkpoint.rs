//! Checkpoints: the whole state of an adapter, to resume it where it stopped (after a restart
//! of the service, say) with the same updates it would have produced.

use super::adapter::Adapter;
use super::gate::GateState;
use super::probation::ProbationState;
use super::refit::MemoryState;
use crate::models::RecurrentModel;
use crate::observer::StateEstimator;

/// Everything needed to resume an adapter where it stopped: Θ*, the version, the window, the
/// state estimate, the accumulated curvature and the running residual scale. Bounded in size
/// like the adapter itself.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AdapterCheckpoint {
    /// Number of the last update.
    pub version: u64,
    /// Θ* in force.
    pub theta: Vec<f64>,
    /// Seq of the last sample used.
    pub last_seq: Option<u64>,
    /// The window's samples (normalised inputs and outputs), oldest first.
    pub window: Vec<(Vec<f64>, Vec<f64>)>,
    /// State estimate at the window's first sample.
    pub start_state: Vec<f64>,
    /// Warm-up samples still to run.
    pub warmup_left: usize,
    /// Accumulated curvature of the curvature-weighted prior; empty for the other priors.
    pub curvature: Vec<f64>,
    /// The information prior's matrix, row-major, when that prior is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub information: Option<Vec<f64>>,
    /// The arrival cost's covariance of the weights, row-major n × n, when that prior is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arrival_covariance: Option<Vec<f64>>,
    /// The observer's current estimate, when one runs (its covariance restarts on restore).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator_state: Option<Vec<f64>>,
    /// The running residual scale of Huber's loss, once a window has set it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_scale: Option<f64>,
    /// The running noise variance of the noise-following prior, once a window has set it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_variance: Option<f64>,
    /// What the validation gate holds, when it is on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gate: Option<GateState>,
    /// Probation's line and trials, when it is on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probation: Option<ProbationState>,
    /// The memory of recent samples, when a refit is configured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory: Option<MemoryState>,
}

/// Why a checkpoint does not fit an adapter.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("checkpoint does not fit the model: {0}")]
pub struct CheckpointMismatch(pub String);

impl Adapter {
    /// A checkpoint of the whole adapter state.
    pub fn checkpoint(&self) -> AdapterCheckpoint {
        let mut checkpoint = AdapterCheckpoint {
            version: self.version,
            theta: self.theta_star.clone(),
            last_seq: self.last_seq,
            window: self.recent.iter().cloned().collect(),
            start_state: self.start_state.clone(),
            warmup_left: self.warmup_left,
            curvature: Vec::new(),
            information: None,
            arrival_covariance: None,
            estimator_state: self.estimator.as_ref().map(|e| e.state().to_vec()),
            residual_scale: self.residual_scale,
            noise_variance: self.noise_variance,
            gate: self.gate.as_ref().map(|g| g.snapshot()),
            probation: self.probation.as_ref().map(|p| p.snapshot()),
            memory: self.memory.as_ref().map(|m| m.snapshot(self.since_refit)),
        };
        self.prior.save(&mut checkpoint);
        checkpoint
    }

    /// Resumes from a checkpoint taken from an adapter of the same model family and sizes.
    ///
    /// # Errors
    /// [`CheckpointMismatch`] if a length does not fit, a value is not finite, or the window is
    /// longer than this adapter's; the adapter is then unchanged.
    pub fn restore(&mut self, checkpoint: &AdapterCheckpoint) -> Result<(), CheckpointMismatch> {
        fits("theta", &checkpoint.theta, self.model.n_params())?;
        fits("start_state", &checkpoint.start_state, self.model.n_states())?;
        let capacity = self.nnarx_lag() + self.config.window_len() + 1;
        if checkpoint.window.len() > capacity {
            return Err(CheckpointMismatch(format!(
                "window of {} samples, this adapter holds at most {capacity}",
                checkpoint.window.len()
            )));
        }
        if checkpoint.window.iter().any(|(u, y)| u.iter().chain(y).any(|v| !v.is_finite())) {
            return Err(CheckpointMismatch("window has a non-finite value".into()));
        }
        let (n_u, n_y) = (self.model.n_inputs(), self.model.n_outputs());
        if checkpoint.window.iter().any(|(u, y)| u.len() != n_u || y.len() != n_y) {
            return Err(CheckpointMismatch(format!(
                "window samples must have {n_u} inputs and {n_y} outputs, as the model"
            )));
        }
        if let Some(x) = &checkpoint.estimator_state {
            fits("estimator_state", x, self.model.n_states())?;
        }
        if let Some(scale) = checkpoint.residual_scale {
            if !(scale.is_finite() && scale >= 0.0) {
                return Err(CheckpointMismatch(format!(
                    "residual_scale must be finite and >= 0, got {scale}"
                )));
            }
        }
        if let Some(variance) = checkpoint.noise_variance {
            if !(variance.is_finite() && variance >= 0.0) {
                return Err(CheckpointMismatch(format!(
                    "noise_variance must be finite and >= 0, got {variance}"
                )));
            }
        }
        // Checked on a copy, so that a refused checkpoint leaves the adapter as it was.
        let gate = restored_part(
            &self.gate,
            &checkpoint.gate,
            |gate, state| gate.restore(state, &self.model),
            ["the validation gate's samples are missing", "gate samples without the validation gate"],
        )?;
        let probation = restored_part(
            &self.probation,
            &checkpoint.probation,
            |probation, state| probation.restore(state, &self.model),
            ["probation's line and trials are missing", "probation's state without probation"],
        )?;
        let (n_u, n_y) = (self.model.n_inputs(), self.model.n_outputs());
        let memory = restored_part(
            &self.memory,
            &checkpoint.memory,
            |memory, state| memory.restore(state, n_u, n_y),
            ["the memory of recent samples is missing", "a memory of recent samples without a refit"],
        )?;
        self.prior.check(checkpoint)?;
        self.model.set_params(&checkpoint.theta).map_err(|e| CheckpointMismatch(e.to_string()))?;
        if let (Some(estimator), Some(x)) = (self.estimator.as_mut(), &checkpoint.estimator_state) {
            estimator.weights_changed(&self.model);
            estimator.set_state(x);
        }
        self.theta_star = checkpoint.theta.clone();
        self.version = checkpoint.version;
        self.last_seq = checkpoint.last_seq;
        self.recent = checkpoint.window.iter().cloned().collect();
        self.start_state = checkpoint.start_state.clone();
        self.warmup_left = checkpoint.warmup_left;
        self.residual_scale = checkpoint.residual_scale;
        self.noise_variance = checkpoint.noise_variance;
        self.gate = gate;
        self.probation = probation;
        self.since_refit = checkpoint.memory.as_ref().map_or(0, |m| m.since_refit);
        self.memory = memory;
        self.prior.restore(checkpoint);
        Ok(())
    }
}

/// Checks that `values`, the checkpoint's field `what`, has `len` finite values.
///
/// # Errors
/// [`CheckpointMismatch`] naming the field and what is wrong with it.
pub(super) fn fits(what: &str, values: &[f64], len: usize) -> Result<(), CheckpointMismatch> {
    if values.len() != len {
        Err(CheckpointMismatch(format!("{what} has {} values, the model needs {len}", values.len())))
    } else if values.iter().any(|x| !x.is_finite()) {
        Err(CheckpointMismatch(format!("{what} has a non-finite value")))
    } else {
        Ok(())
    }
}

/// An optional part of the adapter (`part`, as configured) restored on a copy from its state
/// in a checkpoint, so that a refused checkpoint leaves the adapter as it was; `Err` when the
/// part's restore refuses the state, or with `missing` or `extra` when only one side has it.
fn restored_part<P: Clone, S>(
    part: &Option<P>,
    state: &Option<S>,
    restore: impl Fn(&mut P, &S) -> Result<(), String>,
    [missing, extra]: [&str; 2],
) -> Result<Option<P>, CheckpointMismatch> {
    match (part, state) {
        (Some(part), Some(state)) => {
            let mut restored = part.clone();
            restore(&mut restored, state).map_err(CheckpointMismatch)?;
            Ok(Some(restored))
        }
        (None, None) => Ok(None),
        (Some(_), None) => Err(CheckpointMismatch(missing.into())),
        (None, Some(_)) => Err(CheckpointMismatch(extra.into())),
    }
}
