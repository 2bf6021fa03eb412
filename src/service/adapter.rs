//! The adapter daemon's core: io payloads in, weight updates out. It decodes and checks every
//! payload, feeds the moving-horizon [`Adapter`], counts what it refused and why, keeps the
//! weights in force for the `latest` queryable, and never lets a non-finite weight out.

use super::checkpoint::{model_fingerprint, ServiceCheckpoint, CHECKPOINT_FORMAT_VERSION};
use crate::adaptation::{
    Adapter, AdapterConfig, Sample, SampleRejection, SettingsError, TerminationReason, Update,
};
use crate::messages::{
    decode, IoSample, Metrics, RejectReason, Rejections, Termination, Weights, PROTOCOL_VERSION,
};
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;
use crate::stats::median;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Solve times kept for the median in the metrics: the last 100 windows (100 s at N = 10 and
/// 10 Hz). Every plant of a fleet keeps its own, for as long as it runs: 1000 were 8 KiB a plant,
/// more than its window and weights.
const SOLVE_TIMES_KEPT: usize = 100;

/// What the daemon has seen since its first start (kept in the checkpoint).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CoreCounters {
    /// Payloads received on io.
    pub received: u64,
    /// Samples used.
    pub used: u64,
    /// Samples refused, by reason.
    pub rejected: Rejections,
    /// Gaps in seq.
    pub gaps: u64,
    /// Windows solved.
    pub windows: u64,
    /// Updates whose solution was refused.
    pub refused: u64,
    /// Of those, the updates the validation gate or probation kept out of force (published
    /// as candidates).
    #[serde(default)]
    pub gated: u64,
    /// Updates withheld because a weight was not finite (the adapter should never produce one).
    pub withheld: u64,
    /// Restarts of the plant (a new run id), each of which reset the window.
    #[serde(default)]
    pub restarts: u64,
}

/// A payload that was not used, with the reason it is counted under.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("sample refused ({reason}): {detail}")]
pub struct Rejected {
    /// The counter.
    pub reason: RejectReason,
    /// What was wrong, for the log.
    pub detail: String,
}

/// Why the core could not be set up or resumed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// The adapter settings are invalid.
    #[error("adapter settings: {0}")]
    Config(#[from] SettingsError),
    /// The checkpoint belongs to another model, other settings or another format.
    #[error("checkpoint does not fit: {0}")]
    Checkpoint(String),
}

/// The adapter's view of a plant's io sample.
pub fn adapter_sample(io: &IoSample) -> Sample {
    Sample { seq: io.seq, t: io.t, u: io.u.clone(), y: io.y.clone() }
}

/// Why a solve ended, as the weights message tells it.
pub fn wire_termination(reason: TerminationReason) -> Termination {
    match reason {
        TerminationReason::CostConverged => Termination::CostConverged,
        TerminationReason::StepConverged => Termination::StepConverged,
        TerminationReason::GradientConverged => Termination::GradientConverged,
        TerminationReason::MaxIterations => Termination::MaxIterations,
        TerminationReason::Timeout => Termination::Timeout,
        TerminationReason::NoProgress => Termination::NoProgress,
        TerminationReason::ClosedForm => Termination::ClosedForm,
    }
}

/// The core; see the module documentation.
#[derive(Debug)]
pub struct AdapterCore {
    adapter: Adapter,
    family: &'static str,
    fingerprint: String,
    config: AdapterConfig,
    /// The last weights message, with its `theta` left empty: Θ in force is the adapter's, and
    /// a plant of a fleet keeps one copy of it rather than two (5.8 KiB for the LSTM).
    /// [`Self::latest`] puts it back.
    latest: Weights,
    counters: CoreCounters,
    solve_times: VecDeque<f64>,
    last_solve_ms: Option<f64>,
    /// Run id of the plant's last sample that had one.
    run: Option<u64>,
}

impl AdapterCore {
    /// A core starting from the weights of `file`.
    ///
    /// # Errors
    /// [`CoreError::Config`] if the settings are invalid.
    pub fn new(file: &ModelFile, config: AdapterConfig) -> Result<Self, CoreError> {
        // A service never exports its window problems: a plant keeps only its state.
        let adapter =
            Adapter::for_model_file(file, config.clone()).map_err(CoreError::Config)?.without_last_problem();
        let family = file.model.family().name();
        let latest = Weights {
            version: 0,
            seq_end: 0,
            t: 0.0,
            model: family.to_string(),
            theta: Vec::new(),
            cost_before: None,
            cost_after: None,
            iterations: 0,
            termination: None,
            solve_ms: 0.0,
            accepted: true,
            guarded: false,
            candidate: None,
        };
        Ok(Self {
            adapter,
            family,
            fingerprint: model_fingerprint(file),
            config,
            latest,
            counters: CoreCounters::default(),
            solve_times: VecDeque::new(),
            last_solve_ms: None,
            run: None,
        })
    }

    /// Decodes an io payload and feeds it; `Ok(Some(weights))` when it closed a window.
    ///
    /// # Errors
    /// [`Rejected`] for a payload that was not used (it is counted).
    pub fn handle_payload(&mut self, payload: &[u8]) -> Result<Option<Weights>, Rejected> {
        self.counters.received += 1;
        let sample = decode::<IoSample>(payload).map_err(|e| self.reject(e.reason(), e.to_string()))?;
        self.feed(&sample)
    }

    /// Feeds a decoded sample; `Ok(Some(weights))` when it closed a window.
    ///
    /// # Errors
    /// [`Rejected`] for a sample that was not used (it is counted).
    pub fn handle_sample(&mut self, sample: &IoSample) -> Result<Option<Weights>, Rejected> {
        self.counters.received += 1;
        self.feed(sample)
    }

    fn feed(&mut self, sample: &IoSample) -> Result<Option<Weights>, Rejected> {
        let (n_u, n_y) = (self.adapter.model().n_inputs(), self.adapter.model().n_outputs());
        if sample.u.len() != n_u || sample.y.len() != n_y {
            let detail = format!(
                "u has {} values and y {}, the model takes {n_u} and {n_y}",
                sample.u.len(),
                sample.y.len()
            );
            return Err(self.reject(RejectReason::Dimension, detail));
        }
        if let Some(run) = sample.run {
            // A new run may start seq again; one that continues seq is the same stream.
            let restarted = self.run.is_some_and(|last| last != run)
                && self.adapter.last_seq().is_some_and(|last| sample.seq <= last);
            if restarted {
                self.adapter.restart_stream();
                self.counters.restarts += 1;
                self.counters.gaps += 1;
            }
            self.run = Some(run);
        }
        let gaps_before = self.adapter.counters().gaps;
        let result = self.adapter.push(&adapter_sample(sample));
        self.counters.gaps += self.adapter.counters().gaps - gaps_before;
        let update = match result {
            Ok(update) => update,
            Err(rejection) => {
                let (reason, detail) = match rejection {
                    SampleRejection::Duplicate => {
                        (RejectReason::Duplicate, format!("seq {} again", sample.seq))
                    }
                    SampleRejection::OutOfOrder => (RejectReason::OutOfOrder, format!("seq {}", sample.seq)),
                    // Decoding refuses non-finite values, so only a sample fed directly gets here.
                    SampleRejection::NonFinite => (RejectReason::NonFinite, format!("seq {}", sample.seq)),
                    // Checked above, before a new run may restart the stream.
                    SampleRejection::WrongDimensions => {
                        (RejectReason::Dimension, format!("seq {}", sample.seq))
                    }
                };
                return Err(self.reject(reason, detail));
            }
        };
        self.counters.used += 1;
        Ok(update.and_then(|u| self.publishable(u, sample.t)))
    }

    /// The weights message of an update, or `None` (counted) if a weight is not finite.
    fn publishable(&mut self, update: Update, t: f64) -> Option<Weights> {
        self.counters.windows += 1;
        self.counters.refused += u64::from(!update.accepted);
        self.counters.gated += u64::from(update.candidate.is_some());
        self.last_solve_ms = Some(update.solve_ms);
        if self.solve_times.len() == SOLVE_TIMES_KEPT {
            self.solve_times.pop_front();
        }
        self.solve_times.push_back(update.solve_ms);
        if update.theta.iter().any(|v| !v.is_finite()) {
            self.counters.withheld += 1;
            return None;
        }
        let published = Weights {
            version: update.version,
            seq_end: update.seq_end,
            t,
            model: self.family.to_string(),
            theta: Vec::new(),
            cost_before: Some(update.cost_before).filter(|c| c.is_finite()),
            cost_after: Some(update.cost_after).filter(|c| c.is_finite()),
            iterations: update.iterations as u64,
            termination: Some(wire_termination(update.termination)),
            solve_ms: if update.solve_ms.is_finite() { update.solve_ms.max(0.0) } else { 0.0 },
            accepted: update.accepted,
            guarded: update.guarded,
            candidate: update.candidate,
        };
        self.latest = published.clone();
        Some(Weights { theta: update.theta, ..published })
    }

    fn reject(&mut self, reason: RejectReason, detail: String) -> Rejected {
        self.counters.rejected.count(reason);
        Rejected { reason, detail }
    }

    /// The weights in force (version 0: the model file's), as last published, for the
    /// `latest` queryable.
    pub fn latest(&self) -> Weights {
        Weights { theta: self.adapter.theta().to_vec(), ..self.latest.clone() }
    }

    /// The version of the weights in force, without copying them.
    pub fn version(&self) -> u64 {
        self.latest.version
    }

    /// The counters.
    pub fn counters(&self) -> CoreCounters {
        self.counters
    }

    /// The health message, `uptime_s` being the daemon's.
    pub fn metrics(&self, uptime_s: f64, weights_published: u64) -> Metrics {
        let solve_times: Vec<f64> = self.solve_times.iter().copied().collect();
        let median_solve_ms = (!solve_times.is_empty()).then(|| median(&solve_times));
        let c = &self.counters;
        Metrics {
            protocol_version: PROTOCOL_VERSION,
            uptime_s: if uptime_s.is_finite() { uptime_s } else { 0.0 },
            samples_received: c.received,
            samples_used: c.used,
            rejected: c.rejected,
            gaps: c.gaps,
            windows_solved: c.windows,
            updates_refused: c.refused,
            updates_gated: c.gated,
            weights_published,
            last_solve_ms: self.last_solve_ms,
            median_solve_ms,
            version: self.latest.version,
            last_seq: self.adapter.last_seq(),
        }
    }

    /// Everything needed to resume.
    pub fn checkpoint(&self) -> ServiceCheckpoint {
        ServiceCheckpoint {
            format_version: CHECKPOINT_FORMAT_VERSION,
            family: self.family.to_string(),
            model_fingerprint: self.fingerprint.clone(),
            config: self.config.clone(),
            adapter: self.adapter.checkpoint(),
            counters: self.counters,
            latest: self.latest(),
            run: self.run,
        }
    }

    /// Resumes from a checkpoint written by a core of the same model and settings.
    ///
    /// # Errors
    /// [`CoreError::Checkpoint`] naming what does not fit; the core is then unchanged.
    pub fn restore(&mut self, checkpoint: &ServiceCheckpoint) -> Result<(), CoreError> {
        let refuse = |what: String| Err(CoreError::Checkpoint(what));
        if checkpoint.format_version != CHECKPOINT_FORMAT_VERSION {
            return refuse(format!(
                "format_version {} (expected {CHECKPOINT_FORMAT_VERSION})",
                checkpoint.format_version
            ));
        }
        if checkpoint.model_fingerprint != self.fingerprint || checkpoint.family != self.family {
            return refuse(format!(
                "written for another model ({} {}, this one is {} {})",
                checkpoint.family, checkpoint.model_fingerprint, self.family, self.fingerprint
            ));
        }
        if checkpoint.config != self.config {
            return refuse(format!(
                "written with other adapter settings (differing: {}; its `config` holds the ones it was written with)",
                differing_settings(&checkpoint.config, &self.config).join(", ")
            ));
        }
        if checkpoint.latest.version != checkpoint.adapter.version
            || checkpoint.latest.theta != checkpoint.adapter.theta
        {
            return refuse("its latest weights disagree with the adapter state".into());
        }
        self.adapter.restore(&checkpoint.adapter).map_err(|e| CoreError::Checkpoint(e.to_string()))?;
        self.counters = checkpoint.counters;
        self.latest = Weights { theta: Vec::new(), ..checkpoint.latest.clone() };
        self.run = checkpoint.run;
        Ok(())
    }

    /// The model file with the weights in force.
    pub fn adapted(&self, file: &ModelFile) -> ModelFile {
        let mut adapted = file.clone();
        adapted.model = self.adapter.model().clone();
        adapted
    }
}

/// The top-level adapter settings in which two settings differ, by name, so that a refused
/// checkpoint says what to set to resume from it (after an upgrade that changed the default,
/// say).
fn differing_settings(a: &AdapterConfig, b: &AdapterConfig) -> Vec<String> {
    let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) =
        (serde_json::to_value(a), serde_json::to_value(b))
    else {
        return vec!["the settings".into()];
    };
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort_unstable();
    keys.dedup();
    keys.into_iter().filter(|k| a.get(*k) != b.get(*k)).cloned().collect()
}
