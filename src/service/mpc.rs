//! The controller service's core: io samples in, one command each out; weight updates offered
//! to the controller; the metrics. No network: `lifelong-mpc` wraps it in a Zenoh session, and
//! tests drive it directly.
//!
//! A command answers io sample k (u_k as the plant applied it, y_k) and acts from sample
//! k + 1: the controller steps with one sample of computation delay
//! ([`Controller::step_ahead`]), so the plant never waits for a solve before it samples, and
//! the io stream the adapter learns from holds exactly the inputs that acted.

use std::collections::{BTreeMap, VecDeque};

use crate::control::{Controller, Offer};
use crate::experiment::closed_loop::{ClosedLoopError, ControlScenario};
use crate::messages::{
    decode, ControllerMetrics, IoSample, PlantCommand, RejectReason, Rejections, Weights, WeightsRefusals,
    PROTOCOL_VERSION,
};
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;
use crate::stats::{median, percentile};

/// Steps whose times the metrics summarise.
const TIMES_KEPT: usize = 1000;

/// Why an io sample was refused, or a weights message not taken.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    /// The counter it went to.
    pub reason: &'static str,
    /// What was wrong, for the log.
    pub detail: String,
}

/// What the core has counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MpcCounters {
    /// io messages received.
    pub samples_received: u64,
    /// io samples answered.
    pub samples_used: u64,
    /// io samples refused.
    pub rejected: Rejections,
    /// Weight messages received.
    pub weights_received: u64,
    /// Weight messages refused.
    pub weights_refused: WeightsRefusals,
    /// Steps that held the last command after a failed solve.
    pub held: u64,
}

/// See the module documentation.
#[derive(Debug)]
pub struct MpcCore {
    controller: Controller,
    scenario: ControlScenario,
    family: String,
    n_params: usize,
    tau: f64,
    manipulated: Vec<String>,
    /// Run and seq of the last sample answered.
    last: Option<(Option<u64>, u64)>,
    counters: MpcCounters,
    solve_ms: VecDeque<f64>,
    latest: Option<PlantCommand>,
}

impl MpcCore {
    /// The controller of `scenario`'s control section on `file`'s model, holding the
    /// scenario's initial inputs until its first command.
    ///
    /// # Errors
    /// [`ClosedLoopError`]: a model of another plant, or a control section it does not fit.
    pub fn new(file: &ModelFile, scenario: ControlScenario) -> Result<Self, ClosedLoopError> {
        let signals = scenario.plant.system.signals();
        if file.signals.name != signals.name {
            return Err(ClosedLoopError::OtherPlant {
                model: file.signals.name.clone(),
                scenario: signals.name.clone(),
            });
        }
        let controller = Controller::for_model_file(file, &scenario.control, &scenario.initial_inputs())?;
        let manipulated = controller.setup().manipulated_names().iter().map(|s| s.to_string()).collect();
        Ok(Self {
            family: file.model.family().to_string(),
            n_params: file.model.n_params(),
            tau: signals.tau,
            controller,
            scenario,
            manipulated,
            last: None,
            counters: MpcCounters::default(),
            solve_ms: VecDeque::with_capacity(TIMES_KEPT),
            latest: None,
        })
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The counters.
    pub fn counters(&self) -> MpcCounters {
        self.counters
    }

    /// The last command, for `command/latest`.
    pub fn latest(&self) -> Option<&PlantCommand> {
        self.latest.as_ref()
    }

    fn reject(&mut self, reason: RejectReason, detail: String) -> Refusal {
        self.counters.rejected.count(reason);
        Refusal { reason: reason.as_str(), detail }
    }

    /// One io payload: the command answering it, or why it was refused (and counted).
    ///
    /// # Errors
    /// [`Refusal`]: not an io sample, the wrong number of inputs or outputs, a non-finite
    /// value, or a seq not after the last one of the same run.
    pub fn handle_io(&mut self, payload: &[u8]) -> Result<PlantCommand, Refusal> {
        self.counters.samples_received += 1;
        let io = decode::<IoSample>(payload).map_err(|e| self.reject(e.reason(), e.to_string()))?;
        let model = self.controller.model();
        if io.u.len() != model.n_inputs() || io.y.len() != model.n_outputs() {
            let detail = format!(
                "seq {}: {} inputs and {} outputs, the model has {} and {}",
                io.seq,
                io.u.len(),
                io.y.len(),
                model.n_inputs(),
                model.n_outputs()
            );
            return Err(self.reject(RejectReason::Dimension, detail));
        }
        if let Some((run, seq)) = self.last {
            if run == io.run && io.seq <= seq {
                let reason = if io.seq == seq { RejectReason::Duplicate } else { RejectReason::OutOfOrder };
                return Err(self.reject(reason, format!("seq {} after {seq}", io.seq)));
            }
        }
        let t = io.t + self.tau;
        let reference = self.scenario.setpoint_at(t);
        let command = self
            .controller
            .step_ahead(&io.u, &io.y, &reference)
            .map_err(|e| self.reject(RejectReason::Dimension, e.to_string()))?;
        self.last = Some((io.run, io.seq));
        self.counters.samples_used += 1;
        self.counters.held += u64::from(command.status.holds());
        if self.solve_ms.len() == TIMES_KEPT {
            self.solve_ms.pop_front();
        }
        self.solve_ms.push_back(command.solve_ms);
        let inputs: BTreeMap<String, f64> =
            self.manipulated.iter().cloned().zip(command.manipulated.iter().copied()).collect();
        let message = PlantCommand {
            seq: io.seq,
            t,
            inputs,
            version: command.version,
            solve_ms: command.solve_ms.max(0.0),
            status: command.status.name().to_string(),
            run: io.run,
        };
        self.latest = Some(message.clone());
        Ok(message)
    }

    /// One weights payload, from the `weights` stream or (`latest`) the answer of
    /// `weights/latest`, whose Θ is the adapter's in force whatever its `accepted` says.
    /// Offered to the controller, which takes it at its next step; the version queued, or why
    /// not (counted). Version 0 from `latest` (the model file's weights, which the controller
    /// starts with) is passed over uncounted.
    ///
    /// # Errors
    /// [`Refusal`]: not a weights message, another model family, a Θ of another length or
    /// with non-finite values, not in force at the adapter, or not newer than the version
    /// in force or waiting.
    pub fn handle_weights(&mut self, payload: &[u8], latest: bool) -> Result<Option<u64>, Refusal> {
        self.counters.weights_received += 1;
        let r = &mut self.counters.weights_refused;
        let refuse = |counter: &mut u64, reason: &'static str, detail: String| {
            *counter += 1;
            Refusal { reason, detail }
        };
        let w = match decode::<Weights>(payload) {
            Ok(w) => w,
            Err(e) => {
                return Err(match e.reason() {
                    RejectReason::NonFinite => refuse(&mut r.non_finite, "non_finite", e.to_string()),
                    RejectReason::Dimension => refuse(&mut r.dimension, "dimension", e.to_string()),
                    _ => refuse(&mut r.malformed, "malformed", e.to_string()),
                })
            }
        };
        if w.model != self.family {
            let detail =
                format!("version {}: a {} model, the controller's is {}", w.version, w.model, self.family);
            return Err(refuse(&mut r.malformed, "malformed", detail));
        }
        if w.theta.len() != self.n_params {
            let detail =
                format!("version {}: {} weights, the model has {}", w.version, w.theta.len(), self.n_params);
            return Err(refuse(&mut r.dimension, "dimension", detail));
        }
        if latest && w.version == 0 {
            self.counters.weights_received -= 1;
            return Ok(None);
        }
        match self.controller.offer(w.version, &w.theta, w.accepted || latest) {
            Offer::Queued => Ok(Some(w.version)),
            Offer::NotAccepted => {
                let r = &mut self.counters.weights_refused;
                Err(refuse(&mut r.not_accepted, "not_accepted", format!("version {}", w.version)))
            }
            _ => {
                let r = &mut self.counters.weights_refused;
                let detail =
                    format!("version {}, the controller has {}", w.version, self.controller.version());
                Err(refuse(&mut r.old, "old", detail))
            }
        }
    }

    /// The health message; `uptime_s` and the latencies (median, p99 (ms)) are the service's.
    pub fn metrics(
        &self,
        uptime_s: f64,
        latency_ms: Option<(f64, f64)>,
        published: u64,
    ) -> ControllerMetrics {
        let times: Vec<f64> = self.solve_ms.iter().copied().collect();
        let (solve_ms_median, solve_ms_p99) = match times.is_empty() {
            true => (None, None),
            false => (Some(median(&times)), Some(percentile(&times, 0.99))),
        };
        let c = &self.counters;
        let swaps = self.controller.counters();
        let mut weights_refused = c.weights_refused;
        weights_refused.worse = swaps.worse;
        ControllerMetrics {
            protocol_version: PROTOCOL_VERSION,
            uptime_s: if uptime_s.is_finite() { uptime_s } else { 0.0 },
            samples_received: c.samples_received,
            samples_used: c.samples_used,
            rejected: c.rejected,
            weights_received: c.weights_received,
            weights_refused,
            versions_taken: swaps.taken,
            version: self.controller.version(),
            commands_published: published,
            held: c.held,
            solve_ms_median,
            solve_ms_p99,
            latency_ms_median: latency_ms.map(|l| l.0),
            latency_ms_p99: latency_ms.map(|l| l.1),
            last_seq: self.last.map(|l| l.1),
        }
    }
}
