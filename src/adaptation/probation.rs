//! Probation: the adapter follows the plant on a line of weights of its own, and a version of
//! that line is put in force only after it has predicted the windows that came after it
//! better than the weights in force, by a margin that stands out of its spread.
//!
//! Why: the validation gate judges each update on the windows *before* its own, starting
//! again from the weights in force whenever it refuses one. A drift then moves the weights in
//! force only by the steps the gate lets through, each one window's worth from the weights in
//! force, and on a ramp the model lags. Here the line adapts every window from its own last
//! weights, as an adapter with no gate does, so it follows a drift at once; what it does not do
//! is go into force unseen. Every few windows a copy of the line starts a trial, and is scored
//! on each window that follows, data its solves never saw: a drift's gain shows in each of
//! them, noise's and a transient's do not. A trial that wins by more than `significance`
//! standard errors of its per-window gains, and by `relative_gain` of the cost in force, goes
//! into force with its own state estimate; one that loses by as many standard errors shows the
//! line has wandered, and the line goes back to the weights in force. The line's prior shifts
//! with the verdicts: trials that keep winning ease its dynamics and stiffen its readout, down
//! to `prior_floor`, and the others shift it back.
//! Memory is the line, the trials' weights and a few costs: no sample is kept.

use super::config::{invalid, is_zero, non_negative, one, SettingsError};
use super::gate::DeadZone;
use super::problem::{ProblemError, WindowProblem};
use crate::models::{AnyModel, RecurrentModel};
use crate::stats::mean_and_standard_error;
use serde::{Deserialize, Serialize};

/// Settings of probation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProbationSettings {
    /// Windows a trial is scored on before its verdict, >= 2.
    pub windows: usize,
    /// Windows between the starts of two trials, >= 1.
    pub every: usize,
    /// z >= 0: a trial goes into force when its mean gain per window exceeds z standard
    /// errors of its per-window gains, and the line goes back to the weights in force when
    /// it loses by as much.
    pub significance: f64,
    /// D >= 0, the dead zone: no trial goes into force while the weights in force explain its
    /// windows within D times the model's own error (its validation loss) plus the
    /// measurement noise, as the gate's dead zone; 0 for none.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub dead_zone: f64,
    /// ρ >= 0: a trial goes into force only when its mean gain per window is also at least ρ
    /// times the weights in force's mean cost on those windows; 0 for none. A gain of a few
    /// per cent on two windows is as likely to fit what those windows happened to be as the
    /// plant (one of 1 % and 3 % as a ramp began took a model 1.12 times above the unadapted
    /// one, docs/experiments.md, "A gain worth the change"); a drift's gains are larger.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub relative_gain: f64,
    /// F in (0, 1], how far the line's prior may shift from the readout to the dynamics.
    /// Trials that keep going into force show a plant that changes faster than the readout
    /// alone can follow window by window, so each one halves the prior weights of the
    /// recurrent part of the line's problem, down to F times the set ones, and multiplies
    /// those of the readout by √2, up to 1/√F times; each trial that ends without going into
    /// force takes one such step back. A family with no separate readout (the NNARX, the ESN)
    /// eases all its weights so. 1 for a fixed prior.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub prior_floor: f64,
    /// β in [0, 1), the dead zone's memory: with β > 0 the zone tests a running mean of the
    /// weights in force's cost per value, each window weighing 1 − β (about 1/(1 − β)
    /// windows), instead of their mean over the trial's windows. A stretch where the model is
    /// locally off, as at an operating point it was never right about, then no longer takes
    /// the weights in force out of the zone, while a drift, which raises the error window after
    /// window, still does. 0 for the trial's windows alone.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub zone_memory: f64,
    /// h in [0, 1], the dead zone's hysteresis: once the weights in force have left the zone,
    /// it stays open until their cost is back within h times the model's share of the limit
    /// (D times its own error), plus the noise's. A drift that has taken the model out of the
    /// zone is then followed until the model is nearly as right as it was, instead of only
    /// back to the zone's edge, where a small drift leaves it to lag. 1 for none.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub zone_close: f64,
}

fn is_one(value: &f64) -> bool {
    *value == 1.0
}

impl ProbationSettings {
    /// The default setting's: trials of 2 windows, one starting every window, judged at
    /// z = 2 and by a gain of a tenth of the weights in force's cost, outside a dead zone of
    /// 10 times the model's own error that tests a running mean of about 10 windows and, once
    /// left, stays open until the cost is back within a quarter of that, with the line's
    /// prior shifting down to a floor of 0.1 (docs/experiments.md, "Probation", "The prior's
    /// shift", "A zone that stays open" and "A gain worth the change").
    pub const DEFAULT: Self = Self {
        windows: 2,
        every: 1,
        significance: 2.0,
        dead_zone: 10.0,
        relative_gain: 0.1,
        prior_floor: 0.1,
        zone_memory: 0.9,
        zone_close: 0.25,
    };

    pub(super) fn validate(&self) -> Result<(), SettingsError> {
        if self.windows < 2 {
            return Err(invalid(
                "probation.windows",
                "a trial needs at least 2 windows, whose gains have a spread",
            ));
        }
        if self.every == 0 {
            return Err(invalid("probation.every", "trials start every 1 or more windows"));
        }
        non_negative("probation.significance", self.significance)?;
        non_negative("probation.dead_zone", self.dead_zone)?;
        non_negative("probation.relative_gain", self.relative_gain)?;
        if !(self.prior_floor > 0.0 && self.prior_floor <= 1.0) {
            return Err(invalid("probation.prior_floor", "the prior's floor is a fraction in (0, 1]"));
        }
        if !(0.0..1.0).contains(&self.zone_memory) {
            return Err(invalid("probation.zone_memory", "the dead zone's memory is a fraction in [0, 1)"));
        }
        if !(0.0..=1.0).contains(&self.zone_close) {
            return Err(invalid(
                "probation.zone_close",
                "the dead zone's hysteresis is a fraction in [0, 1]",
            ));
        }
        Ok(())
    }
}

/// One copy of the line under trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Trial {
    /// Its weights.
    pub theta: Vec<f64>,
    /// Its own open-loop state estimate at the current window's start (empty for the NNARX).
    pub state: Vec<f64>,
    /// Its squared prediction error on each window since it started, oldest first.
    pub costs: Vec<f64>,
    /// Its state after the first steps of the window just scored, as many as the steps: what
    /// the window's advance needs, taken from the scoring run instead of run again.
    #[serde(skip)]
    #[schemars(skip)]
    pub ahead: Option<(usize, Vec<f64>)>,
}

/// What probation holds, as a checkpoint carries it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProbationState {
    /// The line's weights.
    pub line: Vec<f64>,
    /// The line's state estimate at the current window's start; `None` while it takes the
    /// weights in force's (after a gap, or after it went back to them).
    pub line_state: Option<Vec<f64>>,
    /// The trials, oldest first.
    pub trials: Vec<Trial>,
    /// The weights in force's squared prediction error on the last windows, oldest first.
    pub in_force_costs: Vec<f64>,
    /// Windows solved since the last trial started.
    pub since_trial: usize,
    /// The factor on the prior weights of the line's recurrent part, in
    /// [[`ProbationSettings::prior_floor`], 1]; its readout's take its inverse square root.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub prior_scale: f64,
    /// With [`ProbationSettings::zone_memory`]: the running mean of the weights in force's
    /// cost per value; `None` before the first window scored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zone_cost: Option<f64>,
    /// Whether the weights in force have left the dead zone and not yet come back within
    /// [`ProbationSettings::zone_close`] of it.
    #[serde(default, skip_serializing_if = "is_false")]
    pub zone_open: bool,
}

fn is_false(value: &bool) -> bool {
    !*value
}

/// What a window's verdict did.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Verdict {
    /// No trial ended, or one ended without a significant difference.
    Pending,
    /// A trial goes into force: its weights and its state estimate at the window's start.
    InForce { theta: Vec<f64>, state: Vec<f64> },
    /// A trial lost significantly: the line went back to the weights in force.
    LineReset,
}

/// Probation; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Probation {
    settings: ProbationSettings,
    /// The NNARX's lag, 0 for the families whose state is estimated.
    lag: usize,
    /// How many of the last weights are the readout (the LSTM's and GRU's output layer), whose
    /// prior weights move against the others'.
    readout: usize,
    state: ProbationState,
    /// A trial starts when the window's samples move on.
    trial_due: bool,
}

impl Probation {
    /// Probation starting with the line at the weights in force.
    pub(super) fn new(settings: ProbationSettings, model: &AnyModel) -> Self {
        Self {
            settings,
            lag: model.as_nnarx().map_or(0, |m| m.config().lag),
            readout: super::prior::readout_len(model).unwrap_or(0),
            state: ProbationState {
                line: model.params().to_vec(),
                line_state: None,
                trials: Vec::new(),
                in_force_costs: Vec::new(),
                since_trial: 0,
                prior_scale: 1.0,
                zone_cost: None,
                zone_open: false,
            },
            trial_due: false,
        }
    }

    /// The line's weights.
    pub(super) fn line(&self) -> &[f64] {
        &self.state.line
    }

    /// What it holds, for a checkpoint.
    pub(super) fn snapshot(&self) -> ProbationState {
        self.state.clone()
    }

    /// Takes what a checkpoint holds; `Err` with what does not fit.
    pub(super) fn restore(&mut self, state: &ProbationState, model: &AnyModel) -> Result<(), String> {
        let (n_params, n_states) = (model.n_params(), model.n_states());
        let state_len = if self.lag == 0 { n_states } else { 0 };
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if state.line.len() != n_params || !finite(&state.line) {
            return Err(format!("probation's line needs {n_params} finite weights"));
        }
        if state.line_state.as_ref().is_some_and(|x| x.len() != state_len || !finite(x)) {
            return Err(format!("probation's line state needs {state_len} finite values"));
        }
        let trials_fit = state.trials.iter().all(|t| {
            t.theta.len() == n_params
                && finite(&t.theta)
                && t.state.len() == state_len
                && finite(&t.state)
                && t.costs.len() < self.settings.windows
                && finite(&t.costs)
        });
        if !trials_fit || state.trials.len() > self.most_trials() {
            return Err("probation's trials do not fit its settings or the model".into());
        }
        if state.zone_cost.is_some_and(|c| !(c.is_finite() && c >= 0.0)) {
            return Err("probation's running cost of the weights in force must be finite and >= 0".into());
        }
        if !(self.settings.prior_floor..=1.0).contains(&state.prior_scale) {
            return Err(format!(
                "probation's prior scale {} is outside [{}, 1]",
                state.prior_scale, self.settings.prior_floor
            ));
        }
        // Every trial is scored beside the weights in force, which hold at least as many costs.
        let costs_fit = state.trials.iter().all(|t| t.costs.len() <= state.in_force_costs.len());
        if state.in_force_costs.len() > self.settings.windows || !finite(&state.in_force_costs) || !costs_fit
        {
            return Err(
                "probation's costs of the weights in force do not fit its settings or its trials".into()
            );
        }
        self.state = state.clone();
        self.trial_due = false;
        Ok(())
    }

    /// Trials running at once: one starts every `every` windows and runs `windows`.
    fn most_trials(&self) -> usize {
        self.settings.windows.div_ceil(self.settings.every.max(1)) + 1
    }

    /// Forgets the trials and the line's state estimate (after a gap in the stream); the
    /// line's weights stay.
    pub(super) fn clear(&mut self) {
        self.state.trials.clear();
        self.state.in_force_costs.clear();
        self.state.line_state = None;
        self.state.since_trial = 0;
        self.trial_due = false;
    }

    /// Scores the window of `problem` (built at the weights in force, from their state
    /// estimate) for the weights in force, `in_force`, and for every trial, from its own
    /// estimate, keeping each trial's state after the window's first `steps` samples, which
    /// leave it when it advances; `model` is left holding `in_force`.
    pub(super) fn score(
        &mut self,
        model: &mut AnyModel,
        problem: &WindowProblem,
        in_force: &[f64],
        steps: usize,
    ) -> Result<(), ProblemError> {
        let mut residuals = Vec::new();
        for trial in &mut self.state.trials {
            model.set_params(&trial.theta)?;
            if self.lag == 0 {
                let (cost, ahead) = squared_from(&trial.state, problem, model, steps, &mut residuals);
                trial.costs.push(cost);
                trial.ahead = Some((steps, ahead));
            } else {
                trial.costs.push(squared(problem, model, &mut residuals)?);
            }
        }
        model.set_params(in_force)?;
        let costs = &mut self.state.in_force_costs;
        costs.push(squared(problem, model, &mut residuals)?);
        if costs.len() > self.settings.windows {
            costs.remove(0);
        }
        Ok(())
    }

    /// The line's window problem: `problem` from the line's weights and state estimate.
    pub(super) fn line_problem(&self, mut problem: WindowProblem) -> WindowProblem {
        problem.prior.clone_from(&self.state.line);
        let scale = self.state.prior_scale;
        if scale != 1.0 {
            let recurrent = problem.prior_weights.len().saturating_sub(self.readout);
            let (dynamics, readout) = problem.prior_weights.split_at_mut(recurrent);
            dynamics.iter_mut().for_each(|w| *w *= scale);
            let stiffer = scale.powf(-0.5);
            readout.iter_mut().for_each(|w| *w *= stiffer);
        }
        if let (0, Some(state)) = (self.lag, &self.state.line_state) {
            problem.initial_state.clone_from(state);
        }
        problem
    }

    /// After the line's solve: its new weights, if it took a step, and the verdict on the
    /// oldest trial if it has been scored on all its windows. `in_force` are the weights in
    /// force, which the line goes back to if the trial lost; within `dead_zone` (per squared
    /// residual, of windows of `values` residuals) no trial goes into force.
    pub(super) fn conclude(
        &mut self,
        step: Option<Vec<f64>>,
        in_force: &[f64],
        dead_zone: Option<(DeadZone, usize)>,
    ) -> Verdict {
        if let Some(theta) = step {
            self.state.line = theta;
        }
        self.state.since_trial += 1;
        if self.state.since_trial >= self.settings.every {
            self.state.since_trial = 0;
            self.trial_due = true;
        }
        self.follow_zone_cost(dead_zone.map(|(_, values)| values));
        let ended = self.state.trials.first().is_some_and(|t| t.costs.len() >= self.settings.windows);
        if !ended {
            return Verdict::Pending;
        }
        let trial = self.state.trials.remove(0);
        let shared = trial.costs.len().min(self.state.in_force_costs.len());
        let in_force_costs = &self.state.in_force_costs[self.state.in_force_costs.len() - shared..];
        let trial_costs = &trial.costs[trial.costs.len() - shared..];
        let gains: Vec<f64> = in_force_costs.iter().zip(trial_costs).map(|(f, t)| f - t).collect();
        let Some((mean, standard_error)) = mean_and_standard_error(&gains) else { return Verdict::Pending };
        let margin = self.settings.significance * standard_error;
        let in_zone = dead_zone.is_some_and(|(zone, values)| self.in_zone(zone, values, in_force_costs));
        if dead_zone.is_some() {
            self.state.zone_open = !in_zone;
        }
        let floor = self.settings.prior_floor;
        let in_force_mean = in_force_costs.iter().sum::<f64>() / shared as f64;
        let large = mean >= self.settings.relative_gain * in_force_mean;
        if mean > margin && mean > 0.0 && large && !in_zone {
            // The trial's costs are now those of the weights in force, on the windows the
            // younger trials share with it.
            self.state.in_force_costs = trial.costs;
            self.state.prior_scale = (0.5 * self.state.prior_scale).max(floor);
            let state = trial.state;
            return Verdict::InForce { theta: trial.theta, state };
        }
        self.state.prior_scale = (2.0 * self.state.prior_scale).min(1.0);
        if -mean > margin && mean < 0.0 {
            self.state.line = in_force.to_vec();
            self.state.line_state = None;
            self.state.trials.clear();
            Verdict::LineReset
        } else {
            Verdict::Pending
        }
    }

    /// A refit becomes the line: its weights, and their state estimate at the current window's
    /// start (unused for the NNARX, whose state is measured).
    pub(super) fn take_refit(&mut self, theta: Vec<f64>, state: Vec<f64>) {
        self.state.line = theta;
        if self.lag == 0 {
            self.state.line_state = Some(state);
        }
    }

    /// Takes the weights in force's cost on the window just scored, per each of its `values`
    /// residuals, into the zone's running mean, with a dead zone and a memory set.
    fn follow_zone_cost(&mut self, values: Option<usize>) {
        let beta = self.settings.zone_memory;
        if let (true, Some(values), Some(last)) = (beta > 0.0, values, self.state.in_force_costs.last()) {
            let cost = last / values.max(1) as f64;
            self.state.zone_cost =
                Some(self.state.zone_cost.map_or(cost, |c| beta * c + (1.0 - beta) * cost));
        }
    }

    /// Whether the weights in force explain their windows within `zone` (per squared residual,
    /// of windows of `values` residuals): their running mean cost with a memory, else their
    /// mean over the windows of `in_force_costs`. While the zone is open, its model share is
    /// taken [`ProbationSettings::zone_close`] times.
    fn in_zone(&self, zone: DeadZone, values: usize, in_force_costs: &[f64]) -> bool {
        let zone = match self.state.zone_open {
            true => DeadZone { model: self.settings.zone_close * zone.model, ..zone },
            false => zone,
        };
        let beta = self.settings.zone_memory;
        if beta > 0.0 {
            // The noise's sampling spread is that of the values the running mean spans.
            let spanned = (values as f64 / (1.0 - beta)) as usize;
            return self.state.zone_cost.unwrap_or(0.0) <= zone.limit(spanned);
        }
        let values = values * in_force_costs.len();
        in_force_costs.iter().sum::<f64>() / values.max(1) as f64 <= zone.limit(values)
    }

    /// Moves the line's and the trials' state estimates past the samples `left` that the
    /// window leaves, each under its own weights, from `in_force_state` (the weights in
    /// force's estimate at the first of them) where the line has none; then starts a trial
    /// if one is due. `model` is left holding `in_force`.
    pub(super) fn advance(
        &mut self,
        model: &mut AnyModel,
        left: &[(Vec<f64>, Vec<f64>)],
        in_force_state: &[f64],
        in_force: &[f64],
    ) -> Result<(), ProblemError> {
        if self.lag == 0 {
            for trial in &mut self.state.trials {
                trial.state = match trial.ahead.take() {
                    Some((steps, state)) if steps == left.len() => state,
                    _ => {
                        model.set_params(&trial.theta)?;
                        run(model, &trial.state, left)
                    }
                };
            }
            model.set_params(&self.state.line)?;
            let from = self.state.line_state.as_deref().unwrap_or(in_force_state);
            self.state.line_state = Some(run(model, from, left));
        }
        if std::mem::take(&mut self.trial_due) {
            let state =
                if self.lag == 0 { self.state.line_state.clone().unwrap_or_default() } else { Vec::new() };
            self.state.trials.push(Trial {
                theta: self.state.line.clone(),
                state,
                costs: Vec::new(),
                ahead: None,
            });
        }
        model.set_params(in_force)?;
        Ok(())
    }
}

/// The window's plain squared prediction error of `model`.
fn squared(problem: &WindowProblem, model: &AnyModel, residuals: &mut Vec<f64>) -> Result<f64, ProblemError> {
    problem.residuals(model, residuals)?;
    Ok(residuals.iter().map(|r| r * r).sum())
}

/// The window's plain squared prediction error of `model` from `state` instead of the
/// window's initial state, and the state after the window's first `steps` inputs: the same
/// steps and readouts as [`squared`] and [`run`], in one pass.
fn squared_from(
    state: &[f64],
    problem: &WindowProblem,
    model: &AnyModel,
    steps: usize,
    residuals: &mut Vec<f64>,
) -> (f64, Vec<f64>) {
    let (nu, ny) = (model.n_inputs(), model.n_outputs());
    let mut x = state.to_vec();
    let mut next = vec![0.0; x.len()];
    let mut y = vec![0.0; ny];
    let mut ahead = (steps == 0).then(|| x.clone());
    residuals.clear();
    let samples = problem.inputs.chunks_exact(nu).zip(problem.outputs.chunks_exact(ny));
    for (k, (u, measured)) in samples.enumerate() {
        model.output(&x, u, &mut y);
        residuals.extend(y.iter().zip(measured).map(|(p, m)| p - m));
        model.step(&x, u, &mut next);
        std::mem::swap(&mut x, &mut next);
        if k + 1 == steps {
            ahead = Some(x.clone());
        }
    }
    (residuals.iter().map(|r| r * r).sum(), ahead.unwrap_or(x))
}

/// `model`'s state after `samples`' inputs from `state`.
fn run(model: &AnyModel, state: &[f64], samples: &[(Vec<f64>, Vec<f64>)]) -> Vec<f64> {
    let mut x = state.to_vec();
    let mut next = vec![0.0; x.len()];
    for (u, _) in samples {
        model.step(&x, u, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{LstmConfig, ModelConfig};

    /// Probation over 4 windows whose one trial has costs `trial` and the weights in force
    /// `in_force`, window by window.
    fn with_costs(trial: &[f64], in_force: &[f64]) -> (Probation, Vec<f64>) {
        let model = AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden: 2 }), 1, 1, 3).unwrap();
        let settings = ProbationSettings {
            windows: 4,
            every: 100,
            significance: 2.0,
            dead_zone: 0.0,
            relative_gain: 0.0,
            prior_floor: 1.0,
            zone_memory: 0.0,
            zone_close: 1.0,
        };
        let mut probation = Probation::new(settings, &model);
        probation.state.line.iter_mut().for_each(|w| *w += 1.0);
        let theta = vec![0.5; model.n_params()];
        probation.state.trials.push(Trial {
            theta: theta.clone(),
            state: vec![0.0; 4],
            costs: trial.to_vec(),
            ahead: None,
        });
        probation.state.in_force_costs = in_force.to_vec();
        (probation, theta)
    }

    #[test]
    fn a_trial_goes_into_force_only_when_its_gain_stands_out_of_its_spread() {
        let in_force = model_weights();
        // A gain in every window: in force, with its costs now the weights in force's.
        let (mut probation, theta) = with_costs(&[1.0, 1.1, 0.9, 1.0], &[2.0; 4]);
        let verdict = probation.conclude(None, &in_force, None);
        assert_eq!(verdict, Verdict::InForce { theta, state: vec![0.0; 4] });
        assert_eq!(probation.state.in_force_costs, vec![1.0, 1.1, 0.9, 1.0]);
        // The same mean gain, from one window: within its spread, nothing happens.
        let (mut probation, _) = with_costs(&[2.0, 2.0, 2.0, -2.0], &[2.0; 4]);
        let line = probation.state.line.clone();
        assert_eq!(probation.conclude(None, &in_force, None), Verdict::Pending);
        assert!(probation.state.trials.is_empty());
        assert_eq!(probation.state.line, line);
        // A loss in every window: the line has wandered and goes back to the weights in force.
        let (mut probation, _) = with_costs(&[3.0, 3.1, 2.9, 3.0], &[2.0; 4]);
        assert_eq!(probation.conclude(None, &in_force, None), Verdict::LineReset);
        assert_eq!(probation.state.line, in_force);
        assert_eq!(probation.state.line_state, None);
    }

    #[test]
    fn a_trial_whose_gain_is_small_beside_the_cost_of_the_weights_in_force_stays_out_of_force() {
        let in_force = model_weights();
        // A gain of 7.5 % of the weights in force's cost, well out of its spread.
        let verdict = |relative_gain: f64| {
            let (mut probation, _) = with_costs(&[1.8, 1.85, 1.9, 1.85], &[2.0; 4]);
            probation.settings.relative_gain = relative_gain;
            let line = probation.state.line.clone();
            let verdict = probation.conclude(None, &in_force, None);
            (matches!(verdict, Verdict::InForce { .. }), probation.state.line == line)
        };
        assert_eq!(verdict(0.0), (true, true));
        assert_eq!(verdict(0.07), (true, true));
        assert_eq!(verdict(0.08), (false, true), "too small a gain: pending, and the line stays");
    }

    #[test]
    fn a_trial_not_yet_scored_on_all_its_windows_waits_and_one_starts_every_so_many() {
        let (mut probation, _) = with_costs(&[1.0, 1.0, 1.0], &[2.0; 3]);
        probation.settings.every = 2;
        let step = vec![0.25; probation.state.line.len()];
        assert_eq!(probation.conclude(Some(step.clone()), &model_weights(), None), Verdict::Pending);
        assert_eq!(probation.state.line, step, "the line takes its step");
        assert_eq!(probation.state.trials.len(), 1);
        assert!(!probation.trial_due);
        assert_eq!(probation.conclude(None, &model_weights(), None), Verdict::Pending);
        assert!(probation.trial_due, "a trial is due every second window");
    }

    #[test]
    fn trials_in_force_shift_the_line_s_prior_to_its_floor_and_trials_that_do_not_shift_it_back() {
        let in_force = model_weights();
        let winning = |scale: f64| {
            let (mut probation, _) = with_costs(&[1.0, 1.1, 0.9, 1.0], &[2.0; 4]);
            probation.settings.prior_floor = 0.3;
            probation.state.prior_scale = scale;
            assert!(matches!(probation.conclude(None, &in_force, None), Verdict::InForce { .. }));
            probation.state.prior_scale
        };
        assert_eq!(winning(1.0), 0.5);
        assert_eq!(winning(0.5), 0.3, "not below the floor");
        let (mut pending, _) = with_costs(&[2.0, 2.0, 2.0, -2.0], &[2.0; 4]);
        pending.state.prior_scale = 0.3;
        assert_eq!(pending.conclude(None, &in_force, None), Verdict::Pending);
        assert_eq!(pending.state.prior_scale, 0.6);
        let (mut losing, _) = with_costs(&[3.0, 3.1, 2.9, 3.0], &[2.0; 4]);
        losing.state.prior_scale = 0.6;
        assert_eq!(losing.conclude(None, &in_force, None), Verdict::LineReset);
        assert_eq!(losing.state.prior_scale, 1.0, "not above the set weights");
        // The line's problem carries the shifted weights: the recurrent part's eased, the
        // readout's (the last 3 of this LSTM, 1 output of 2 hidden units and a bias) stiffened.
        let problem = WindowProblem {
            initial_state: vec![0.0; 4],
            inputs: vec![0.0; 3],
            outputs: vec![0.0; 3],
            prior: in_force.clone(),
            prior_weights: vec![2.0; in_force.len()],
            residual_weights: Vec::new(),
        };
        pending.state.prior_scale = 0.25;
        let weights = pending.line_problem(problem).prior_weights;
        let (recurrent, readout) = weights.split_at(weights.len() - 3);
        assert!(recurrent.iter().all(|w| *w == 0.5) && readout.iter().all(|w| *w == 4.0), "{weights:?}");
    }

    #[test]
    fn with_a_memory_one_bad_window_stays_in_the_zone_and_a_lasting_rise_leaves_it() {
        // Windows of 10 values; the zone's limit is 1 per value (no noise).
        let zone = DeadZone { model: 1.0, noise: 0.0 };
        let (mut probation, _) = with_costs(&[], &[]);
        probation.settings.zone_memory = 0.9;
        let mut window = |cost: f64| {
            probation.state.in_force_costs = vec![cost];
            probation.follow_zone_cost(Some(10));
            (probation.in_zone(zone, 10, &[cost]), probation.in_zone_without_memory(zone, cost))
        };
        // A right model's windows at half the limit, then one window 4 times over it: the
        // trial's windows alone would leave the zone, the running mean stays in it.
        for _ in 0..20 {
            assert_eq!(window(5.0), (true, true));
        }
        assert_eq!(window(40.0), (true, false));
        // Windows 1.5 times over the limit, one after the other, leave it within a few.
        let left = (1..=30).find(|_| !window(15.0).0).expect("a lasting rise leaves the zone");
        assert!((2..=15).contains(&left), "after {left} windows");
    }

    #[test]
    fn with_a_hysteresis_a_zone_once_left_stays_open_until_the_cost_is_well_back_in_it() {
        // Windows of 10 values; the zone's limit is 1 per value (no noise), and 0.25 while open.
        let zone = DeadZone { model: 1.0, noise: 0.0 };
        let in_force = model_weights();
        // A trial that wins clearly over weights in force costing `cost` per value: whether it
        // goes into force, and whether the zone is open after it.
        let verdict = |close: f64, open: bool, cost: f64| {
            let (mut probation, _) = with_costs(&[0.1, 0.11, 0.09, 0.1], &[10.0 * cost; 4]);
            probation.settings.zone_close = close;
            probation.state.zone_open = open;
            let verdict = probation.conclude(None, &in_force, Some((zone, 10)));
            (matches!(verdict, Verdict::InForce { .. }), probation.state.zone_open)
        };
        assert_eq!(verdict(0.25, false, 0.8), (false, false), "in the zone");
        assert_eq!(verdict(0.25, false, 1.5), (true, true), "out of it: it opens");
        assert_eq!(verdict(0.25, true, 0.5), (true, true), "open, within the zone but not well in");
        assert_eq!(verdict(0.25, true, 0.2), (false, false), "well back in: it closes");
        assert_eq!(verdict(1.0, true, 0.5), (false, false), "without a hysteresis, in at once");
    }

    #[test]
    fn scoring_a_trial_gives_its_cost_and_the_state_its_advance_would_reach() {
        let (mut probation, theta) = with_costs(&[], &[]);
        let mut model = AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden: 2 }), 1, 1, 3).unwrap();
        let trial_state = vec![0.1, -0.2, 0.3, 0.05];
        probation.state.trials[0].state.clone_from(&trial_state);
        let samples: Vec<(Vec<f64>, Vec<f64>)> =
            (0..6).map(|k| (vec![(0.7 * k as f64).sin()], vec![0.1 * k as f64])).collect();
        let problem = WindowProblem {
            initial_state: vec![0.0; 4],
            inputs: samples.iter().flat_map(|(u, _)| u.clone()).collect(),
            outputs: samples.iter().flat_map(|(_, y)| y.clone()).collect(),
            prior: model_weights(),
            prior_weights: vec![1.0; model.n_params()],
            residual_weights: Vec::new(),
        };
        let in_force = model_weights();
        probation.score(&mut model, &problem, &in_force, 5).unwrap();
        // The cost is the plain squared error of the trial's weights from its own state.
        let mut check = model.clone();
        check.set_params(&theta).unwrap();
        let from_trial = WindowProblem { initial_state: trial_state.clone(), ..problem.clone() };
        let expected = squared(&from_trial, &check, &mut Vec::new()).unwrap();
        assert_eq!(probation.state.trials[0].costs, vec![expected]);
        assert_eq!(model.params(), in_force.as_slice());
        // The advance past the 5 samples that leave takes the state the scoring run reached.
        probation.advance(&mut model, &samples[..5], &[0.0; 4], &in_force).unwrap();
        assert_eq!(probation.state.trials[0].state, run(&check, &trial_state, &samples[..5]));
        assert_eq!(probation.state.trials[0].ahead, None);
    }

    impl Probation {
        /// The zone's verdict on one window of 10 values without a memory.
        fn in_zone_without_memory(&self, zone: DeadZone, cost: f64) -> bool {
            let plain =
                Self { settings: ProbationSettings { zone_memory: 0.0, ..self.settings }, ..self.clone() };
            plain.in_zone(zone, 10, &[cost])
        }
    }

    fn model_weights() -> Vec<f64> {
        AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden: 2 }), 1, 1, 3).unwrap().params().to_vec()
    }
}
