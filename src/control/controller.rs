//! The controller: state estimate, disturbance estimate, one solve per sample, model swaps at
//! step boundaries.
//!
//! Timing follows the estimators' convention: at sample k the estimator holds x̂_k (from data
//! up to k − 1), y_k has just been measured (before u_k acts) and the measured disturbances at
//! k are known. The step updates d̂ from y_k − g(x̂_k), solves for u_k from x̂_k, and then feeds
//! (u_k, y_k) to the estimator for x̂_{k+1}. Every command respects the limits exactly: the
//! solver's iterates are feasible, and the first move is clamped once more to the box and the
//! rate window around the last command, so rounding cannot push it out either.

use std::collections::VecDeque;
use std::time::Instant;

use super::config::{ControlConfig, ControlSetup};
use super::problem::MpcProblem;
use super::solver::{solve, Failure, SolveStatus};
use super::swap::{history_error, Offer, Past, SwapCounters};
use super::ControlError;
use crate::adaptation::Update;
use crate::model_file::ModelFile;
use crate::models::{AnyModel, RecurrentModel};
use crate::observer::{AnyEstimator, StateEstimator};
use crate::rng::Rng;

/// One step's command and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// The full input vector in plant units: the manipulated inputs as commanded, the others as
    /// measured.
    pub inputs: Vec<f64>,
    /// The manipulated inputs, plant units, in the control section's order.
    pub manipulated: Vec<f64>,
    /// How the solve ended; on a failure the last command is held.
    pub status: SolveStatus,
    /// Gauss-Newton iterations.
    pub iterations: usize,
    /// J at the moves taken.
    pub cost: f64,
    /// Wall-clock time of the step's solve (ms).
    pub solve_ms: f64,
    /// Version of the weights used (0: the model the controller started with).
    pub version: u64,
}

/// `want` clamped to the box [min, max] and to the rate window around `last` (a command within
/// the box), such that the checks `min <= v <= max` and `|v - last| <= rate` hold as computed
/// in floating point: the clamp to `last ± rate` can round an ulp past the rate, so the move is
/// then shortened until it does not (and the last command is held if it never did).
pub fn limit_command(want: f64, last: f64, (min, max, rate): (f64, f64, f64)) -> f64 {
    let (lo, hi) = (min.max(last - rate), max.min(last + rate));
    let mut v = if want.is_nan() { last } else { want.clamp(lo.min(hi), hi.max(lo)) };
    for _ in 0..64 {
        if v >= min && v <= max && (v - last).abs() <= rate {
            return v;
        }
        v = (last + (v - last) * (1.0 - 1e-12)).clamp(min, max);
    }
    last
}

/// A nonlinear MPC on a recurrent model; see the module documentation.
#[derive(Debug)]
pub struct Controller {
    setup: ControlSetup,
    model: AnyModel,
    version: u64,
    estimator: AnyEstimator,
    disturbance: Vec<f64>,
    last: Vec<f64>,
    last_plant: Vec<f64>,
    plan: Vec<f64>,
    pending: Option<(u64, Vec<f64>)>,
    history: VecDeque<Past>,
    counters: SwapCounters,
    samples: u64,
    signs: Vec<f64>,
    dither_rng: Rng,
    last_problem: Option<StepProblem>,
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), ControlError> {
    if expected == found {
        Ok(())
    } else {
        Err(ControlError::Dimension { what, expected, found })
    }
}

impl Controller {
    /// A controller on `model` for the validated `setup`, holding `initial_input` (the plant's
    /// full input vector, plant units) until its first step.
    ///
    /// # Errors
    /// [`ControlError`] if the sizes do not fit, a manipulated input starts outside its limits,
    /// or the estimator cannot be built.
    pub fn new(model: AnyModel, setup: ControlSetup, initial_input: &[f64]) -> Result<Self, ControlError> {
        check_len("inputs", setup.inputs.len(), model.n_inputs())?;
        check_len("outputs", setup.outputs.len(), model.n_outputs())?;
        check_len("initial input", model.n_inputs(), initial_input.len())?;
        let last: Vec<f64> = initial_input.iter().zip(&setup.inputs).map(|(v, a)| a.to_model(*v)).collect();
        for (mv, (min, max, _)) in setup.manipulated.iter().zip(setup.limits()) {
            let value = initial_input[mv.index];
            if !(value >= min && value <= max) {
                return Err(ControlError::InitialOutOfBounds {
                    name: setup.input_names[mv.index].clone(),
                    value,
                    min,
                    max,
                });
            }
        }
        let dither_seed = setup.dither.as_ref().map_or(0, |d| d.2);
        let setup_last_plant = setup.manipulated.iter().map(|mv| initial_input[mv.index]).collect();
        let mut estimator = setup.estimator.build(&model)?;
        estimator.reset(&model);
        Ok(Self {
            disturbance: vec![0.0; setup.n_controlled()],
            plan: Vec::new(),
            setup,
            model,
            version: 0,
            estimator,
            last_plant: setup_last_plant,
            last,
            pending: None,
            history: VecDeque::new(),
            counters: SwapCounters::default(),
            samples: 0,
            signs: Vec::new(),
            dither_rng: Rng::for_stream(dither_seed, &[3]),
            last_problem: None,
        })
    }

    /// A controller on a model file's model and signals.
    ///
    /// # Errors
    /// As [`ControlConfig::validate`] and [`new`](Self::new).
    pub fn for_model_file(
        file: &ModelFile,
        config: &ControlConfig,
        initial_input: &[f64],
    ) -> Result<Self, ControlError> {
        let setup = config.validate(&file.signals, &file.normalisation)?;
        Self::new(file.model.clone(), setup, initial_input)
    }

    /// The validated settings.
    pub fn setup(&self) -> &ControlSetup {
        &self.setup
    }
    /// The model in force.
    pub fn model(&self) -> &AnyModel {
        &self.model
    }
    /// The version of the weights in force.
    pub fn version(&self) -> u64 {
        self.version
    }
    /// What became of the versions offered.
    pub fn counters(&self) -> SwapCounters {
        self.counters
    }
    /// The disturbance estimate d̂ of each controlled output, model units.
    pub fn disturbance(&self) -> &[f64] {
        &self.disturbance
    }
    /// The state estimate x̂ for the next step.
    pub fn state(&self) -> &[f64] {
        self.estimator.state()
    }

    /// Offers a version of the weights; it goes into force at the next step, if `accepted` and
    /// (with a check window) no worse on the last samples.
    pub fn offer(&mut self, version: u64, theta: &[f64], accepted: bool) -> Offer {
        self.counters.offered += 1;
        if !accepted {
            self.counters.not_accepted += 1;
            return Offer::NotAccepted;
        }
        let newest = self.pending.as_ref().map_or(self.version, |p| p.0.max(self.version));
        if version <= newest || theta.len() != self.model.n_params() || theta.iter().any(|v| !v.is_finite()) {
            self.counters.invalid += 1;
            return Offer::Invalid;
        }
        if self.pending.replace((version, theta.to_vec())).is_some() {
            self.counters.superseded += 1;
        }
        Offer::Queued
    }

    /// [`offer`](Self::offer) of an adapter's update.
    pub fn offer_update(&mut self, update: &Update) -> Offer {
        self.offer(update.version, &update.theta, update.accepted)
    }

    fn take_pending(&mut self) {
        let Some((version, theta)) = self.pending.take() else {
            return;
        };
        let mut candidate = self.model.clone();
        if candidate.set_params(&theta).is_err() {
            self.counters.invalid += 1;
            return;
        }
        if self.setup.swap.check_samples.is_some() {
            let outputs = self.setup.controlled_indices();
            let old = history_error(&self.model, &self.history, &outputs);
            let new = history_error(&candidate, &self.history, &outputs);
            // A non-finite error of the new version counts as worse.
            if new.partial_cmp(&old).is_none_or(|o| o == std::cmp::Ordering::Greater) {
                self.counters.worse += 1;
                return;
            }
        }
        self.model = candidate;
        self.version = version;
        self.estimator.weights_changed(&self.model);
        self.counters.taken += 1;
    }

    /// The warm start: the last plan's levels one sample on, as moves from the last command.
    fn warm_start(&self) -> Vec<f64> {
        let (np, nmv) = (self.setup.horizon, self.setup.n_manipulated());
        let mut z = vec![0.0; self.setup.n_variables()];
        if self.plan.len() != np * nmv {
            return z;
        }
        for (m, mv) in self.setup.manipulated.iter().enumerate() {
            let mut level = self.last[mv.index];
            for (j, &s) in self.setup.starts.iter().enumerate() {
                let want = self.plan[(s + 1).min(np - 1) * nmv + m];
                z[j * nmv + m] = want - level;
                level = want;
            }
        }
        z
    }

    /// One sample: `measured` is the plant's full input vector in plant units (the manipulated
    /// entries are ignored, the others are held over the horizon), `y` the outputs just
    /// measured (NaN for a missing one), `reference` the setpoint of each controlled output.
    /// A waiting version of the weights goes into force first.
    ///
    /// # Errors
    /// [`ControlError::Dimension`] for slices of the wrong length; numerical trouble is not an
    /// error but a held command with a [`SolveStatus::Failed`].
    pub fn step(&mut self, measured: &[f64], y: &[f64], reference: &[f64]) -> Result<Command, ControlError> {
        self.check_step(measured, y, reference)?;
        self.take_pending();
        let began = Instant::now();
        let setup = &self.setup;
        let mut base: Vec<f64> = measured.iter().zip(&setup.inputs).map(|(v, a)| a.to_model(*v)).collect();
        for mv in &setup.manipulated {
            base[mv.index] = self.last[mv.index];
        }
        let y_model: Vec<f64> = y.iter().zip(&setup.outputs).map(|(v, a)| a.to_model(*v)).collect();
        let x = self.estimator.state().to_vec();
        self.update_disturbance(&x, &base, &y_model);
        let (inputs, status, iterations, cost) = self.decide(&x, &base, measured, reference)?;
        let setup = &self.setup;
        let mut applied = base;
        for mv in &setup.manipulated {
            applied[mv.index] = setup.inputs[mv.index].to_model(inputs[mv.index]);
        }
        let solve_ms = began.elapsed().as_secs_f64() * 1e3;
        self.measured(x, applied, y_model);
        self.last_plant = self.setup.manipulated.iter().map(|mv| inputs[mv.index]).collect();
        let manipulated = self.setup.manipulated.iter().map(|mv| inputs[mv.index]).collect();
        Ok(Command { inputs, manipulated, status, iterations, cost, solve_ms, version: self.version })
    }

    /// One sample of a loop with a sample of computation delay, as over a network: `applied`
    /// is the plant's full input vector in plant units as it acted at sample k (the manipulated
    /// entries what the plant really applied, which may be a held command), `y` the outputs
    /// measured at k (NaN for a missing one), `reference` the setpoint of each controlled
    /// output at k + 1. The estimator takes (u_k, y_k) to x̂_{k+1}, and the command returned is
    /// u_{k+1}, solved from x̂_{k+1} with the measured inputs held at their values at k and
    /// limited against u_k. A waiting version of the weights goes into force first.
    ///
    /// # Errors
    /// As [`step`](Self::step).
    pub fn step_ahead(
        &mut self,
        applied: &[f64],
        y: &[f64],
        reference: &[f64],
    ) -> Result<Command, ControlError> {
        self.check_step(applied, y, reference)?;
        self.take_pending();
        let began = Instant::now();
        let setup = &self.setup;
        let u: Vec<f64> = applied.iter().zip(&setup.inputs).map(|(v, a)| a.to_model(*v)).collect();
        let y_model: Vec<f64> = y.iter().zip(&setup.outputs).map(|(v, a)| a.to_model(*v)).collect();
        let x = self.estimator.state().to_vec();
        self.update_disturbance(&x, &u, &y_model);
        self.last_plant = self.setup.manipulated.iter().map(|mv| applied[mv.index]).collect();
        self.measured(x, u.clone(), y_model);
        let next = self.estimator.state().to_vec();
        let (inputs, status, iterations, cost) = self.decide(&next, &u, applied, reference)?;
        let solve_ms = began.elapsed().as_secs_f64() * 1e3;
        let manipulated = self.setup.manipulated.iter().map(|mv| inputs[mv.index]).collect();
        Ok(Command { inputs, manipulated, status, iterations, cost, solve_ms, version: self.version })
    }

    /// The problem the last step solved (for checking it against another solver).
    pub fn last_problem(&self) -> Option<&StepProblem> {
        self.last_problem.as_ref()
    }

    fn check_step(&self, inputs: &[f64], y: &[f64], reference: &[f64]) -> Result<(), ControlError> {
        let setup = &self.setup;
        check_len("measured inputs", setup.inputs.len(), inputs.len())?;
        check_len("outputs", setup.outputs.len(), y.len())?;
        check_len("reference", setup.n_controlled(), reference.len())
    }

    /// d̂ from the output measured at the state estimate `x` under inputs `u` (model units).
    fn update_disturbance(&mut self, x: &[f64], u: &[f64], y_model: &[f64]) {
        let setup = &self.setup;
        let mut estimate = vec![0.0; self.model.n_outputs()];
        self.model.output(x, u, &mut estimate);
        if setup.offset_free {
            for (d, c) in self.disturbance.iter_mut().zip(&setup.controlled) {
                let e = y_model[c.0] - estimate[c.0];
                if e.is_finite() {
                    *d = (1.0 - setup.filter) * *d + setup.filter * e;
                }
            }
        }
    }

    /// The estimator and the check window take the sample (x̂_k, u_k, y_k), model units.
    fn measured(&mut self, x: Vec<f64>, u: Vec<f64>, y_model: Vec<f64>) {
        self.estimator.update(&self.model, &u, &y_model);
        if let Some(w) = self.setup.swap.check_samples {
            self.history.push_back(Past { x, u: u.clone(), y: y_model });
            while self.history.len() > w {
                self.history.pop_front();
            }
        }
        self.last = u;
    }

    /// The command from the state estimate `x` with the inputs `base` (model units, the
    /// manipulated entries the last command) held: the full input vector in plant units
    /// (`measured`'s entries but the manipulated ones), how the solve ended, its iterations
    /// and cost.
    fn decide(
        &mut self,
        x: &[f64],
        base: &[f64],
        measured: &[f64],
        reference: &[f64],
    ) -> Result<(Vec<f64>, SolveStatus, usize, f64), ControlError> {
        let setup = &self.setup;
        let target: Vec<f64> = reference
            .iter()
            .zip(&setup.controlled)
            .zip(&self.disturbance)
            .map(|((r, c), d)| setup.outputs[c.0].to_model(*r) - if setup.offset_free { *d } else { 0.0 })
            .collect();
        let finite = x.iter().chain(&target).chain(base).all(|v| v.is_finite());
        let solution = if finite {
            let problem = MpcProblem::new(&self.model, setup, x, base, target.clone())?;
            let start = self.warm_start();
            let solution = solve(&problem, &start, &setup.solver);
            if !solution.status.holds() {
                self.plan = problem
                    .inputs(&solution.z)
                    .chunks(base.len())
                    .flat_map(|u| setup.manipulated.iter().map(|mv| u[mv.index]))
                    .collect();
            }
            self.last_problem = Some(StepProblem {
                x: x.to_vec(),
                base: base.to_vec(),
                target,
                start,
                z: solution.z.clone(),
            });
            Some(solution)
        } else {
            None
        };
        let (status, iterations, cost) = match &solution {
            Some(s) => (s.status, s.iterations, s.cost),
            None => (SolveStatus::Failed(Failure::NonFiniteEstimate), 0, f64::NAN),
        };
        // The command in plant units, clamped to the limits as written.
        let mut inputs = measured.to_vec();
        for (m, mv) in setup.manipulated.iter().enumerate() {
            let last = self.last_plant[m];
            inputs[mv.index] = match &solution {
                Some(s) if !status.holds() => limit_command(
                    setup.inputs[mv.index].to_plant(self.last[mv.index] + s.z[m]),
                    last,
                    mv.plant,
                ),
                _ => last,
            };
        }
        if status.holds() {
            self.plan.clear();
        }
        if let Some((period, amplitude, _)) = &setup.dither {
            if self.samples % *period as u64 == 0 {
                self.signs = (0..amplitude.len())
                    .map(|_| if self.dither_rng.uniform() < 0.5 { -1.0 } else { 1.0 })
                    .collect();
            }
            for (m, mv) in setup.manipulated.iter().enumerate() {
                let v = inputs[mv.index] + amplitude[m] * self.signs[m];
                inputs[mv.index] = limit_command(v, self.last_plant[m], mv.plant);
            }
        }
        self.samples += 1;
        Ok((inputs, status, iterations, cost))
    }
}

/// One step's problem as solved, model units: enough to build its [`MpcProblem`] again.
#[derive(Debug, Clone, PartialEq)]
pub struct StepProblem {
    /// The state estimate the horizon starts from.
    pub x: Vec<f64>,
    /// The inputs held (the manipulated entries the last command).
    pub base: Vec<f64>,
    /// r − d̂ for each controlled output.
    pub target: Vec<f64>,
    /// The warm start the solver was given.
    pub start: Vec<f64>,
    /// The moves it found.
    pub z: Vec<f64>,
}
