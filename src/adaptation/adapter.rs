//! The adapter: a pure state machine fed plant samples one by one. It keeps only the current
//! window (memory does not grow with run time) and a state estimate at the window's start, and
//! every N samples solves the window problem and returns an update.
//!
//! Timeline of one window ending at sample k: the window holds samples k−N … k, the model is
//! simulated from the estimate x̂_{k−N} with u_{k−N} … u_k, and after the solve the estimate
//! moves to x̂_k, the model's state after N steps with the new weights. Sample k is then the
//! first of the next window, as in the paper, where windows share their boundary sample.

use super::config::{invalid, AdapterConfig, SettingsError};
use super::gate::{DeadZone, ValidationGate};
use super::prior::{self, WindowPrior};
use super::probation::{Probation, Verdict};
use super::problem::{ProblemError, WindowProblem};
use super::refit::{self, RecentMemory};
use super::robust::WindowLoss;
use super::solver::{LevenbergMarquardt, SolveOutcome, TerminationReason};
use crate::data::Normalisation;
use crate::model_file::ModelFile;
use crate::models::{AnyModel, Family, RecurrentModel};
use crate::observer::{AnyEstimator, EstimatorConfig, StateEstimator};
use std::collections::VecDeque;
use std::time::Instant;

/// Largest difference, as a fraction of τ, between the time step of two consecutive samples
/// and τ before the adapter treats them as separated by a gap.
pub const TIME_STEP_TOLERANCE: f64 = 0.01;

/// One plant sample in physical units: u_k and y_k (measured before u_k acts).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Sequence number; consecutive samples differ by one.
    pub seq: u64,
    /// Time of the sample (s) on the plant's clock.
    pub t: f64,
    /// Input, as many values as the model has inputs.
    pub u: Vec<f64>,
    /// Output, as many values as the model has outputs.
    pub y: Vec<f64>,
}

/// Why a sample was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
#[non_exhaustive]
pub enum SampleRejection {
    /// A value is NaN or infinite.
    #[error("non-finite value")]
    NonFinite,
    /// The same seq as the previous sample.
    #[error("duplicate seq")]
    Duplicate,
    /// A seq lower than the previous sample's.
    #[error("seq out of order")]
    OutOfOrder,
    /// `u` or `y` does not have the model's length.
    #[error("wrong dimensions")]
    WrongDimensions,
}

/// The result of one window.
#[derive(Debug, Clone, PartialEq)]
pub struct Update {
    /// Number of this update, from 1; it continues across gaps.
    pub version: u64,
    /// Seq of the window's last sample.
    pub seq_end: u64,
    /// Θ in force after the update (the previous one if it was not accepted).
    pub theta: Vec<f64>,
    /// Window cost at the previous weights.
    pub cost_before: f64,
    /// Window cost at the solution.
    pub cost_after: f64,
    /// Solver iterations.
    pub iterations: usize,
    /// Why the solver stopped.
    pub termination: TerminationReason,
    /// The window's time in milliseconds: its solve, with the gate's verdict or probation's
    /// scoring and state updates (wall clock; the only field that varies between runs).
    pub solve_ms: f64,
    /// False when no new weights went into force (no decrease, the stability guard, the
    /// validation gate, or probation while no trial has won): `theta` is then the weights in
    /// force before the window.
    pub accepted: bool,
    /// True when the stability guard shrank or refused the step.
    pub guarded: bool,
    /// Weights solved but kept out of force, published as a candidate: the update the
    /// validation gate refused, or probation's line while no trial of it has won; `None` when
    /// the update went into force or there is none.
    pub candidate: Option<Vec<f64>>,
}

/// Counters of what the adapter has seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AdapterCounters {
    /// Samples used.
    pub samples: u64,
    /// Samples refused because a value was not finite.
    pub rejected_non_finite: u64,
    /// Samples refused as duplicates.
    pub rejected_duplicate: u64,
    /// Samples refused as out of order.
    pub rejected_out_of_order: u64,
    /// Samples refused because `u` or `y` did not have the model's length.
    pub rejected_dimensions: u64,
    /// Gaps in seq, each of which reset the window.
    pub gaps: u64,
    /// Windows solved.
    pub windows: u64,
    /// Updates refused.
    pub refused: u64,
    /// Updates shrunk or refused by the stability guard.
    pub guarded: u64,
    /// Updates the validation gate or probation kept out of force (candidates).
    pub gated: u64,
}

/// What the refits on the memory of recent samples did (see `refit`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RefitRecord {
    /// Refits run.
    pub runs: u64,
    /// Seconds they took in all (wall clock, on the thread that pushed the samples).
    pub seconds: f64,
    /// The last refit's objective over the memory before and after, `None` before the first or
    /// when it found nothing better.
    pub last_loss: Option<[f64; 2]>,
}

/// The adapter; see the module documentation.
#[derive(Debug)]
pub struct Adapter {
    pub(super) model: AnyModel,
    pub(super) normalisation: Normalisation,
    pub(super) config: AdapterConfig,
    pub(super) theta_star: Vec<f64>,
    pub(super) version: u64,
    /// The current window's samples, normalised, oldest first; for NNARX preceded by `lag`
    /// samples from which the window's initial state is read.
    pub(super) recent: VecDeque<(Vec<f64>, Vec<f64>)>,
    /// State estimate at the first window sample (LSTM, GRU, ESN).
    pub(super) start_state: Vec<f64>,
    pub(super) warmup_left: usize,
    pub(super) updating: bool,
    pub(super) last_seq: Option<u64>,
    /// Time of the last sample used, to tell a gap in the plant's clock.
    pub(super) last_t: Option<f64>,
    /// The plant's sampling time, when known: consecutive samples whose times differ from it
    /// by more than [`TIME_STEP_TOLERANCE`] of it count as a gap.
    pub(super) tau: Option<f64>,
    /// The model's own mean squared error per normalised output, when known: the unit of the
    /// gate's dead zone.
    pub(super) model_error: Option<f64>,
    /// The window problem's prior, with its solve and what it learns from window to window.
    pub(super) prior: Box<dyn WindowPrior>,
    /// Running size σ̂ of the residuals at the prior weights, for Huber's loss; `None` before
    /// the first window.
    pub(super) residual_scale: Option<f64>,
    /// Running variance σ̂² of the white measurement noise, for the noise-following prior.
    pub(super) noise_variance: Option<f64>,
    /// The recent held-out windows of the validation gate, when it is on.
    pub(super) gate: Option<ValidationGate>,
    /// Probation's line and trials, when it is on.
    pub(super) probation: Option<Probation>,
    /// The memory of the last samples the windows left, when a refit is configured.
    pub(super) memory: Option<RecentMemory>,
    /// Windows solved since the last refit.
    pub(super) since_refit: usize,
    /// What the refits did so far.
    pub(super) refits: RefitRecord,
    /// The observer, when one is configured (never for the NNARX, whose state is measured).
    pub(super) estimator: Option<AnyEstimator>,
    /// The last window problem, while `keep_problem`.
    pub(super) last_problem: Option<WindowProblem>,
    /// Whether the last window problem is kept (for export), or dropped after its solve.
    pub(super) keep_problem: bool,
    pub(super) solver: LevenbergMarquardt,
    pub(super) counters: AdapterCounters,
}

impl Adapter {
    /// An adapter starting from `model`'s weights as Θ*_0.
    ///
    /// # Errors
    /// [`SettingsError`] naming the setting that is invalid or does not fit the model.
    pub fn new(
        model: AnyModel,
        normalisation: Normalisation,
        config: AdapterConfig,
    ) -> Result<Self, SettingsError> {
        config.validate()?;
        let theta_star = model.params().to_vec();
        let start_state = model.initial_state();
        let solver = LevenbergMarquardt::new(config.solver.clone());
        let estimator = match (&config.estimator, model.family()) {
            (_, Family::Nnarx) | (EstimatorConfig::OpenLoop, _) => None,
            (chosen, family) if !chosen.applies_to(family) => {
                return Err(invalid(
                    "estimator",
                    format!("estimator {chosen:?} does not apply to the {family} family"),
                ));
            }
            (chosen, _) => {
                Some(chosen.build(&model).map_err(|e| invalid("estimator", format!("estimator: {e}")))?)
            }
        };
        if estimator.is_some() && config.window_len() != config.horizon {
            return Err(invalid(
                "window",
                "a window longer than the horizon needs the open-loop state estimate",
            ));
        }
        let prior = prior::build(&config, &model)?;
        if config.gate.is_some() && estimator.is_some() {
            return Err(invalid("gate", "the validation gate needs the open-loop state estimate"));
        }
        let gate = config.gate.map(|g| ValidationGate::new(g, config.horizon, &model));
        if config.probation.is_some() && estimator.is_some() {
            return Err(invalid("probation", "probation needs the open-loop state estimate"));
        }
        let probation = config.probation.map(|p| Probation::new(p, &model));
        let memory = config.refit.map(|r| RecentMemory::new(r.memory));
        Ok(Self {
            memory,
            since_refit: 0,
            refits: RefitRecord::default(),
            probation,
            prior,
            residual_scale: None,
            noise_variance: None,
            gate,
            estimator,
            warmup_left: config.warmup,
            updating: true,
            model,
            normalisation,
            config,
            theta_star,
            version: 0,
            recent: VecDeque::new(),
            start_state,
            last_seq: None,
            last_t: None,
            tau: None,
            model_error: None,
            last_problem: None,
            keep_problem: true,
            solver,
            counters: AdapterCounters::default(),
        })
    }

    /// Tells the adapter the plant's sampling time τ (s), so that a sample whose time does not
    /// follow the previous one's by τ counts as a gap, as a missing seq does.
    pub fn with_sampling_time(mut self, tau: f64) -> Self {
        self.tau = Some(tau);
        self
    }

    /// Tells the adapter the model's own error, the mean squared error per normalised output it
    /// reached offline (its validation loss), which the gate's dead zone is measured in.
    pub fn with_model_error(mut self, mse: f64) -> Self {
        self.model_error = Some(mse).filter(|e| e.is_finite() && *e >= 0.0);
        self
    }

    /// An adapter that drops each window problem after its solve instead of keeping the last
    /// for [`Adapter::last_problem`]: a service that never exports one saves twice the size of
    /// Θ per plant (the problem's prior and prior weights).
    pub fn without_last_problem(mut self) -> Self {
        self.keep_problem = false;
        self.last_problem = None;
        self
    }

    /// An adapter for a model file: its model, normalisation, sampling time and own error.
    ///
    /// # Errors
    /// [`SettingsError`] naming the setting that is invalid or does not fit the model.
    pub fn for_model_file(file: &ModelFile, config: AdapterConfig) -> Result<Self, SettingsError> {
        Ok(Self::new(file.model.clone(), file.normalisation.clone(), config)?
            .with_sampling_time(file.signals.tau)
            .with_model_error(file.provenance.outcome.validation_loss))
    }

    /// The weights in force, Θ*.
    pub fn theta(&self) -> &[f64] {
        &self.theta_star
    }

    /// Number of the last update (0 before the first).
    pub fn version(&self) -> u64 {
        self.version
    }

    /// What the adapter has seen so far.
    pub fn counters(&self) -> AdapterCounters {
        self.counters
    }

    /// The model with the weights in force.
    pub fn model(&self) -> &AnyModel {
        &self.model
    }

    /// The last window problem solved (one is kept, so memory stays constant), for export;
    /// `None` before the first window and after [`Adapter::without_last_problem`].
    pub fn last_problem(&self) -> Option<&WindowProblem> {
        self.last_problem.as_ref()
    }

    /// Seq of the last sample used.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    /// Samples held: the window (and the NNARX history); bounded by N + 1 + lag.
    pub fn held_samples(&self) -> usize {
        self.recent.len()
    }

    /// Turns the updates on or off. While off, windows still roll and the state estimate
    /// follows the plant, so updates can resume at any sample. A configured
    /// `adapt_between_s` decides instead, sample by sample.
    pub fn set_updating(&mut self, updating: bool) {
        self.updating = updating;
    }

    pub(super) fn nnarx_lag(&self) -> usize {
        self.model.as_nnarx().map_or(0, |m| m.config().lag)
    }

    /// Feeds one sample. Returns an update when the sample closes a window.
    ///
    /// # Errors
    /// [`SampleRejection`] for a sample that is not used; the adapter is unchanged by it.
    pub fn push(&mut self, sample: &Sample) -> Result<Option<Update>, SampleRejection> {
        if sample.u.len() != self.model.n_inputs() || sample.y.len() != self.model.n_outputs() {
            self.counters.rejected_dimensions += 1;
            return Err(SampleRejection::WrongDimensions);
        }
        if sample.u.iter().chain(&sample.y).chain([&sample.t]).any(|v| !v.is_finite()) {
            self.counters.rejected_non_finite += 1;
            return Err(SampleRejection::NonFinite);
        }
        if let Some(last) = self.last_seq {
            if sample.seq == last {
                self.counters.rejected_duplicate += 1;
                return Err(SampleRejection::Duplicate);
            }
            if sample.seq < last {
                self.counters.rejected_out_of_order += 1;
                return Err(SampleRejection::OutOfOrder);
            }
            let clock_jumped = match (self.tau, self.last_t) {
                (Some(tau), Some(last_t)) => ((sample.t - last_t) - tau).abs() > TIME_STEP_TOLERANCE * tau,
                _ => false,
            };
            if sample.seq > last + 1 || clock_jumped {
                self.counters.gaps += 1;
                self.reset_window();
            }
        }
        self.last_seq = Some(sample.seq);
        self.last_t = Some(sample.t);
        self.counters.samples += 1;
        if let Some([from, until]) = self.config.adapt_between_s {
            self.updating = sample.t >= from && sample.t < until;
        }
        let u = self.normalisation.input(&sample.u);
        let y = self.normalisation.output(&sample.y);
        if self.estimator.is_some() {
            return Ok(self.push_observed(sample.seq, u, y));
        }
        let lag = self.nnarx_lag();
        if self.warmup_left > 0 && lag == 0 {
            // Run the state estimate forward with the weights in force; no window yet.
            if let Some((u_prev, _)) = self.recent.pop_back() {
                let mut next = vec![0.0; self.start_state.len()];
                self.model.step(&self.start_state, &u_prev, &mut next);
                self.start_state = next;
            }
            self.recent.push_back((u, y));
            self.warmup_left -= 1;
            return Ok(None);
        }
        self.recent.push_back((u, y));
        if self.recent.len() < lag + self.config.window_len() + 1 {
            return Ok(None);
        }
        if !self.updating {
            self.advance_window();
            return Ok(None);
        }
        let update = self.solve_window(sample.seq);
        Ok(Some(update))
    }

    /// The observer path: the estimator sees every sample, and a window starts from its
    /// estimate at the window's first sample. After a solve the estimator continues with the new
    /// weights.
    fn push_observed(&mut self, seq: u64, u: Vec<f64>, y: Vec<f64>) -> Option<Update> {
        let estimator = self.estimator.as_ref()?;
        let x_k = estimator.state().to_vec();
        let mut update = None;
        if self.warmup_left > 0 {
            self.warmup_left -= 1;
            self.recent.clear();
            self.start_state = x_k;
        } else {
            if self.recent.is_empty() {
                self.start_state = x_k.clone();
            }
            self.recent.push_back((u.clone(), y.clone()));
            if self.recent.len() > self.config.horizon {
                if self.updating {
                    update = Some(self.solve_window(seq));
                    if let Some(estimator) = self.estimator.as_mut() {
                        estimator.weights_changed(&self.model);
                    }
                }
                // The window's last sample starts the next window, at the observer's estimate.
                self.recent.drain(..self.recent.len() - 1);
                self.start_state = x_k;
            }
        }
        if let Some(estimator) = self.estimator.as_mut() {
            estimator.update(&self.model, &u, &y);
        }
        if self.recent.is_empty() {
            self.recent.push_back((u, y));
        }
        update
    }

    /// Forgets the window after a gap: the state estimate starts again from the model's initial
    /// state and runs a warm-up before the next window; Θ* and the version are kept.
    /// Starts over after the plant restarted: the next sample may have any seq. The window and
    /// the state estimate restart as after a gap (counted as one); Θ* and the version stay.
    pub fn restart_stream(&mut self) {
        self.last_seq = None;
        self.counters.gaps += 1;
        self.reset_window();
    }

    fn reset_window(&mut self) {
        self.recent.clear();
        self.start_state = self.model.initial_state();
        self.warmup_left = self.config.warmup;
        if let Some(estimator) = self.estimator.as_mut() {
            estimator.reset(&self.model);
        }
        if let Some(gate) = self.gate.as_mut() {
            gate.clear();
        }
        if let Some(probation) = self.probation.as_mut() {
            probation.clear();
        }
        if let Some(memory) = self.memory.as_mut() {
            memory.clear();
        }
    }

    fn window_problem(&self) -> Result<WindowProblem, ProblemError> {
        let lag = self.nnarx_lag();
        let window = self.recent.iter().skip(lag);
        let inputs: Vec<f64> = window.clone().flat_map(|(u, _)| u.iter().copied()).collect();
        let outputs: Vec<f64> = window.flat_map(|(_, y)| y.iter().copied()).collect();
        let initial_state = match self.model.as_nnarx() {
            Some(nnarx) => {
                let history = self.recent.iter().take(lag);
                let ys: Vec<f64> = history.clone().flat_map(|(_, y)| y.iter().copied()).collect();
                let us: Vec<f64> = history.flat_map(|(u, _)| u.iter().copied()).collect();
                nnarx.state_from_history(&ys, &us)?
            }
            None => self.start_state.clone(),
        };
        let prior_weights = self.prior.weights();
        Ok(WindowProblem {
            initial_state,
            inputs,
            outputs,
            prior: self.theta_star.clone(),
            prior_weights,
            residual_weights: Vec::new(),
        })
    }

    /// What the residuals at the weights in force (which the model holds between windows)
    /// set: the running noise variance and, through it, the prior weights of the
    /// noise-following prior; the residual weights of a robust loss and its running scale.
    fn weigh_residuals(&mut self, problem: &mut WindowProblem) -> Result<(), ProblemError> {
        if self.config.loss == WindowLoss::Squared && self.config.noise_following.is_none() {
            return Ok(());
        }
        let mut residuals = Vec::new();
        problem.residuals(&self.model, &mut residuals)?;
        if let Some(noise) = &self.config.noise_following {
            self.noise_variance =
                noise.next_variance(&residuals, self.model.n_outputs(), self.noise_variance);
            let factor = noise.factor(self.noise_variance);
            problem.prior_weights.iter_mut().for_each(|w| *w *= factor);
        }
        if let Some((weights, scale)) = self.config.loss.residual_weights(&residuals, self.residual_scale) {
            problem.residual_weights = weights;
            self.residual_scale = Some(scale);
        }
        Ok(())
    }

    /// The validation gate's verdict on `theta` against the weights in force: true when the
    /// gate is off, or `theta` predicts its windows at least as well; false while it holds no
    /// window to score (after a gap), since nothing then shows the update does no harm.
    fn passes_gate(&mut self, theta: &[f64]) -> bool {
        let dead_zone = self.dead_zone();
        let Some(gate) = &self.gate else { return true };
        gate.passes(&mut self.model, theta, &self.theta_star, dead_zone).unwrap_or(false)
    }

    /// The gate's dead zone: D times the model's own error, and the running noise variance;
    /// `None` when it is off or the model's error is unknown.
    fn dead_zone(&self) -> Option<DeadZone> {
        let zone = match (&self.config.gate, &self.config.probation) {
            (Some(gate), _) => gate.dead_zone,
            (None, Some(probation)) => probation.dead_zone,
            (None, None) => 0.0,
        };
        let model_error = self.model_error.filter(|_| zone > 0.0)?;
        Some(DeadZone { model: zone * model_error, noise: self.noise_variance.unwrap_or(0.0) })
    }

    /// One window, in the paper's steps: the window's problem (eq. 2, the prior's weights
    /// scaled to the noise, the residuals weighed by the loss), its solve, and what is put in
    /// force; then the state estimate moves on under the weights in force.
    fn solve_window(&mut self, seq_end: u64) -> Update {
        self.counters.windows += 1;
        self.version += 1;
        let solved = self.window_problem().and_then(|mut problem| {
            // Probation's scoring of its trials is part of the window's work: count it in the
            // window's time, as the gate's verdict is.
            let scoring = Instant::now();
            if let Some(probation) = self.probation.as_mut() {
                probation.score(&mut self.model, &problem, &self.theta_star, self.config.horizon)?;
                problem = probation.line_problem(problem);
                self.model.set_params(probation.line())?;
            }
            let scoring = scoring.elapsed().as_secs_f64();
            self.weigh_residuals(&mut problem)?;
            let mut outcome = self.prior.solve(&mut self.solver, &mut self.model, &problem)?;
            outcome.seconds += scoring;
            Ok((problem, outcome))
        });
        let mut update = match solved {
            Ok((problem, outcome)) => self.conclude(problem, outcome, seq_end),
            Err(_) => Update {
                version: self.version,
                seq_end,
                theta: self.theta_star.clone(),
                cost_before: f64::NAN,
                cost_after: f64::NAN,
                iterations: 0,
                termination: TerminationReason::NoProgress,
                solve_ms: 0.0,
                accepted: false,
                guarded: false,
                candidate: None,
            },
        };
        self.counters.refused += u64::from(!update.accepted);
        self.counters.guarded += u64::from(update.guarded);
        // The model keeps Θ*; without an observer the estimate moves to the window's last
        // sample under it (the observer path moves it itself).
        let _ = self.model.set_params(&self.theta_star);
        if self.estimator.is_none() {
            let advancing = Instant::now();
            self.advance_window();
            // Under probation the line's and the trials' states move on with the window: that
            // is its work too.
            if self.probation.is_some() && update.solve_ms > 0.0 {
                update.solve_ms += advancing.elapsed().as_secs_f64() * 1e3;
            }
        }
        update
    }

    /// What a solved window puts in force: the solution if it lowered the window's cost, as
    /// far as the stability guard lets it and if the validation gate passes it (else it is
    /// published as a candidate); then the prior learns from the window.
    fn conclude(&mut self, problem: WindowProblem, outcome: SolveOutcome, seq_end: u64) -> Update {
        let improved =
            outcome.cost_after < outcome.cost_before && outcome.theta.iter().all(|v| v.is_finite());
        let (theta, guarded) = if improved {
            let base = self.probation.as_ref().map_or(self.theta_star.as_slice(), |p| p.line()).to_vec();
            self.guard(&base, &outcome.theta)
        } else {
            (None, false)
        };
        // The gate's verdict and what the prior learns are part of the window's work: count
        // them in its time.
        let clock = Instant::now();
        let (theta, candidate) = match theta {
            _ if self.probation.is_some() => self.conclude_probation(theta),
            Some(theta) if !self.passes_gate(&theta) => (None, Some(theta)),
            theta => (theta, None),
        };
        let accepted = theta.is_some();
        if let Some(theta) = theta {
            self.theta_star = theta;
        }
        self.counters.gated += u64::from(candidate.is_some());
        // The prior learns from the window at the weights that solved it: the line's, under
        // probation.
        let _ =
            self.model.set_params(self.probation.as_ref().map_or(self.theta_star.as_slice(), |p| p.line()));
        self.prior.absorb(&self.model, &problem);
        let _ = self.model.set_params(&self.theta_star);
        let seconds = outcome.seconds + clock.elapsed().as_secs_f64();
        if self.keep_problem {
            self.last_problem = Some(problem);
        }
        Update {
            version: self.version,
            seq_end,
            theta: self.theta_star.clone(),
            cost_before: outcome.cost_before,
            cost_after: if accepted { outcome.cost_after } else { outcome.cost_before },
            iterations: outcome.iterations,
            termination: outcome.termination,
            solve_ms: seconds * 1e3,
            accepted,
            guarded,
            candidate,
        }
    }

    /// Probation's part of a window: the line takes the step, and a trial that wins goes into
    /// force with its state estimate. What is put in force, if anything, and else the line as
    /// the candidate.
    fn conclude_probation(&mut self, step: Option<Vec<f64>>) -> (Option<Vec<f64>>, Option<Vec<f64>>) {
        let dead_zone =
            self.dead_zone().map(|zone| (zone, (self.config.window_len() + 1) * self.model.n_outputs()));
        let Some(probation) = self.probation.as_mut() else { return (step, None) };
        let verdict = probation.conclude(step, &self.theta_star, dead_zone);
        self.refit_line();
        match verdict {
            Verdict::InForce { theta, state } => {
                if !state.is_empty() {
                    self.start_state = state;
                }
                (Some(theta), None)
            }
            Verdict::Pending | Verdict::LineReset => {
                (None, self.probation.as_ref().map(|p| p.line().to_vec()))
            }
        }
    }

    /// Every `refit.every` windows, the refit of probation's line on the memory, which then
    /// becomes the line, with its state estimate at the window's start.
    fn refit_line(&mut self) {
        let (Some(settings), Some(memory), Some(probation)) =
            (self.config.refit, self.memory.as_ref(), self.probation.as_mut())
        else {
            return;
        };
        self.since_refit += 1;
        if self.since_refit < settings.every || memory.len() < settings.segment {
            return;
        }
        self.since_refit = 0;
        let clock = Instant::now();
        let line = probation.line().to_vec();
        let found = refit::refit(&mut self.model, memory, &settings, &line);
        self.refits.last_loss = found.as_ref().map(|f| [f.loss_before, f.loss_after]);
        if let Some(found) = found {
            probation.take_refit(found.theta, found.state);
        }
        let _ = self.model.set_params(&self.theta_star);
        self.refits.runs += 1;
        self.refits.seconds += clock.elapsed().as_secs_f64();
    }

    /// What the refits on the memory of recent samples did so far.
    pub fn refits(&self) -> RefitRecord {
        self.refits
    }

    /// The stability guard: Θ itself, a shrunk step from `base` towards it, or `None`; and
    /// whether the guard acted.
    fn guard(&mut self, base: &[f64], theta: &[f64]) -> (Option<Vec<f64>>, bool) {
        if !self.config.stability_guard {
            return (Some(theta.to_vec()), false);
        }
        let _ = self.model.set_params(base);
        let Some(before) = self.model.stability_residual() else { return (Some(theta.to_vec()), false) };
        if before >= 0.0 {
            // The condition does not hold for the current weights: there is nothing to keep.
            return (Some(theta.to_vec()), false);
        }
        let mut fraction = 1.0;
        for _ in 0..6 {
            let candidate: Vec<f64> =
                base.iter().zip(theta).map(|(old, new)| old + fraction * (new - old)).collect();
            if self.model.set_params(&candidate).is_ok()
                && self.model.stability_residual().is_some_and(|r| r < 0.0)
            {
                return (Some(candidate), fraction < 1.0);
            }
            fraction *= 0.5;
        }
        (None, true)
    }

    /// Moves the window start forward by N samples: the estimate there is the model's state
    /// under the weights now in force.
    fn advance_window(&mut self) {
        let lag = self.nnarx_lag();
        // Keep what the next window shares with this one: with the paper's window (= N) only
        // the last sample; with a longer window W, its last W + 1 − N samples.
        let keep = lag + self.config.window_len() + 1 - self.config.horizon;
        let dropped = self.recent.len().saturating_sub(keep);
        // What the gate or probation takes from the samples that leave the window.
        let keeps_left = self.gate.is_some() || self.probation.is_some() || self.memory.is_some();
        let left: Vec<(Vec<f64>, Vec<f64>)> = match keeps_left {
            true => self.recent.iter().take(dropped).cloned().collect(),
            false => Vec::new(),
        };
        if let Some(gate) = self.gate.as_mut() {
            gate.record(&left, &self.start_state, &self.model);
        }
        if let Some(probation) = self.probation.as_mut() {
            let _ = probation.advance(&mut self.model, &left, &self.start_state, &self.theta_star);
        }
        if let Some(memory) = self.memory.as_mut() {
            memory.extend(&left);
        }
        if lag == 0 {
            let mut x = self.start_state.clone();
            let mut next = vec![0.0; x.len()];
            for (u, _) in self.recent.iter().take(dropped) {
                self.model.step(&x, u, &mut next);
                std::mem::swap(&mut x, &mut next);
            }
            self.start_state = x;
        }
        while self.recent.len() > keep {
            self.recent.pop_front();
        }
        debug_assert!(self.recent.back().is_some_and(|(_, y)| y.len() == self.model.n_outputs()));
    }
}
