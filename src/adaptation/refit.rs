//! The refit on a memory of recent data: the last M samples the windows left behind, and every
//! few windows the weights that explain all of them, found from probation's line and handed back
//! to it as its next step.
//!
//! Why: a window holds N + 1 samples, and on a slow plant (the quadruple tank's levels settle
//! over minutes, its window spans 20 s) no window shows a change of a static gain; the window
//! problem's prior moves the weights by a small step each time, and after a large drift the
//! adapted model stays tens of times its before-drift error however long it runs. The memory
//! spans many settling times at constant size, and a refit on it, warm-started from the line,
//! reaches what each window alone cannot. It goes into force only as probation's trials do:
//! after it predicted the windows that followed it significantly better than the weights in
//! force, so a refit that fitted noise on a still plant stays on the line and out of force.

use super::config::{invalid, SettingsError};
use crate::models::{AnyModel, ModelError, RecurrentModel, Workspace};
use crate::training::{axpy, dot, Lbfgs, LbfgsPoint};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Settings of the memory and its refit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RefitSettings {
    /// M: samples the memory keeps, the last that left the windows, >= `segment`.
    pub memory: usize,
    /// Windows between two refits, >= 1.
    pub every: usize,
    /// Samples of one stretch of the refit's objective, each simulated from the model's
    /// initial state; consecutive stretches overlap by `washout`.
    pub segment: usize,
    /// Samples each stretch runs before it is scored, so that it forgets its start; < `segment`.
    pub washout: usize,
    /// Weight μ_r of ‖Θ − Θ_line‖² beside the mean squared error per value, >= 0.
    pub mu: f64,
    /// L-BFGS iterations of one refit, >= 1.
    pub iterations: usize,
    /// Which weights the refit moves.
    #[serde(default)]
    pub part: RefitPart,
}

/// Which weights a refit moves.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RefitPart {
    /// Every weight.
    #[default]
    All,
    /// All but the recurrent matrices of the LSTM and GRU (every weight of the other
    /// families): the inputs' weights, the biases and the readout.
    NotRecurrent,
    /// Only an affine correction of each input and each output, 2 (n_u + n_y) numbers
    /// folded into the weights (LSTM and GRU; every weight of the other families).
    Affine,
}

impl RefitSettings {
    pub(super) fn validate(&self) -> Result<(), SettingsError> {
        if self.segment <= self.washout || self.washout == 0 {
            return Err(invalid("refit.segment", "a stretch needs 0 < washout < segment samples"));
        }
        if self.memory < self.segment {
            return Err(invalid(
                "refit.memory",
                "the memory must hold at least one stretch (memory >= segment)",
            ));
        }
        if self.every == 0 || self.iterations == 0 {
            return Err(invalid("refit.every", "refits need every >= 1 and iterations >= 1"));
        }
        super::config::non_negative("refit.mu", self.mu)
    }
}

/// What the memory holds, as a checkpoint carries it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MemoryState {
    /// The samples' normalised inputs, flat, oldest first.
    pub inputs: Vec<f64>,
    /// Their normalised outputs, flat.
    pub outputs: Vec<f64>,
    /// Windows solved since the last refit.
    pub since_refit: usize,
}

/// The last samples, normalised, oldest first, at most `capacity` of them.
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct RecentMemory {
    capacity: usize,
    inputs: VecDeque<f64>,
    outputs: VecDeque<f64>,
    samples: usize,
}

impl RecentMemory {
    pub(super) fn new(capacity: usize) -> Self {
        Self { capacity, ..Self::default() }
    }

    /// Samples held.
    pub(super) fn len(&self) -> usize {
        self.samples
    }

    /// Takes the samples that left a window, dropping the oldest beyond the capacity.
    pub(super) fn extend(&mut self, left: &[(Vec<f64>, Vec<f64>)]) {
        for (u, y) in left {
            self.inputs.extend(u);
            self.outputs.extend(y);
            self.samples += 1;
        }
        let excess = self.samples.saturating_sub(self.capacity);
        if excess > 0 {
            let (nu, ny) = (self.inputs.len() / self.samples, self.outputs.len() / self.samples);
            self.inputs.drain(..excess * nu);
            self.outputs.drain(..excess * ny);
            self.samples = self.capacity;
        }
    }

    /// Forgets everything (after a gap: what follows is not contiguous with it).
    pub(super) fn clear(&mut self) {
        self.inputs.clear();
        self.outputs.clear();
        self.samples = 0;
    }

    /// What it holds, for a checkpoint.
    pub(super) fn snapshot(&self, since_refit: usize) -> MemoryState {
        let (inputs, outputs) = self.flat();
        MemoryState { inputs, outputs, since_refit }
    }

    /// Takes what a checkpoint holds, for a model of `n_inputs` and `n_outputs`; `Err` with
    /// what does not fit.
    pub(super) fn restore(
        &mut self,
        state: &MemoryState,
        n_inputs: usize,
        n_outputs: usize,
    ) -> Result<(), String> {
        let samples = state.inputs.len() / n_inputs.max(1);
        let fits = state.inputs.len() == samples * n_inputs && state.outputs.len() == samples * n_outputs;
        if !fits || samples > self.capacity {
            return Err(format!(
                "the memory needs as many samples of {n_inputs} inputs as of {n_outputs} outputs, at most {}",
                self.capacity
            ));
        }
        if state.inputs.iter().chain(&state.outputs).any(|v| !v.is_finite()) {
            return Err("the memory has a non-finite value".into());
        }
        self.inputs = state.inputs.iter().copied().collect();
        self.outputs = state.outputs.iter().copied().collect();
        self.samples = samples;
        Ok(())
    }

    /// The samples as flat inputs and outputs.
    pub(super) fn flat(&self) -> (Vec<f64>, Vec<f64>) {
        (self.inputs.iter().copied().collect(), self.outputs.iter().copied().collect())
    }
}

/// What a refit found.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Refit {
    /// The weights.
    pub theta: Vec<f64>,
    /// Their state at the sample after the memory's last, run from the model's initial state
    /// over the whole memory.
    pub state: Vec<f64>,
    /// The objective (mean squared error per value over the memory's stretches, with the
    /// anchor's term) at the start.
    pub loss_before: f64,
    /// The objective at `theta`.
    pub loss_after: f64,
}

/// The refit's objective over the memory's stretches: mean squared error per value plus
/// μ_r ‖Θ − Θ₀‖², and its gradient, at `theta`.
struct Objective<'a> {
    inputs: &'a [f64],
    outputs: &'a [f64],
    stretches: Vec<(usize, usize)>,
    washout: usize,
    mu: f64,
    anchor: &'a [f64],
    /// Weights the refit keeps, whose gradient is zeroed.
    frozen: Vec<std::ops::Range<usize>>,
    /// With an affine correction: the directions P_k, Θ = Θ₀ + Σ z_k P_k.
    directions: Option<Vec<Vec<f64>>>,
}

impl Objective<'_> {
    /// The weights of the refit's variables: Θ itself, or Θ₀ + P z.
    fn weights(&self, variables: &[f64]) -> Vec<f64> {
        match &self.directions {
            None => variables.to_vec(),
            Some(directions) => {
                let mut theta = self.anchor.to_vec();
                for (z, direction) in variables.iter().zip(directions) {
                    axpy(&mut theta, *z, direction);
                }
                theta
            }
        }
    }

    /// The refit's variables at the start: Θ₀, or z = 0.
    fn start(&self) -> Vec<f64> {
        self.directions.as_ref().map_or_else(|| self.anchor.to_vec(), |d| vec![0.0; d.len()])
    }

    /// The objective and its gradient in the refit's variables.
    fn at(
        &self,
        model: &mut dyn RecurrentModel,
        workspace: &mut Workspace,
        variables: &[f64],
    ) -> Result<(f64, Vec<f64>), ModelError> {
        let (loss, grad) = self.evaluate(model, workspace, &self.weights(variables))?;
        match &self.directions {
            None => Ok((loss, grad)),
            Some(directions) => Ok((loss, directions.iter().map(|d| dot(d, &grad)).collect())),
        }
    }

    fn evaluate(
        &self,
        model: &mut dyn RecurrentModel,
        workspace: &mut Workspace,
        theta: &[f64],
    ) -> Result<(f64, Vec<f64>), ModelError> {
        model.set_params(theta)?;
        let (nu, ny) = (model.n_inputs(), model.n_outputs());
        let x0 = model.initial_state();
        let mut grad = vec![0.0; theta.len()];
        let mut part = vec![0.0; theta.len()];
        let mut loss = 0.0;
        for &(start, len) in &self.stretches {
            let u = &self.inputs[start * nu..(start + len) * nu];
            let y = &self.outputs[start * ny..(start + len) * ny];
            loss += model.loss_and_gradient_in(workspace, &x0, u, y, self.washout, &mut part)?;
            grad.iter_mut().zip(&part).for_each(|(g, p)| *g += p);
        }
        let n = self.stretches.len().max(1) as f64;
        grad.iter_mut().for_each(|g| *g /= n);
        loss /= n;
        for ((g, t), a) in grad.iter_mut().zip(theta).zip(self.anchor) {
            *g += 2.0 * self.mu * (t - a);
            loss += self.mu * (t - a) * (t - a);
        }
        for range in &self.frozen {
            grad[range.clone()].iter_mut().for_each(|g| *g = 0.0);
        }
        Ok((loss, grad))
    }
}

/// The stretches of `samples`: `segment` long, each starting `segment − washout` after the
/// previous, the last ending at the last sample.
fn stretches(samples: usize, segment: usize, washout: usize) -> Vec<(usize, usize)> {
    if samples < segment {
        return Vec::new();
    }
    let stride = segment - washout;
    let count = (samples - segment) / stride + 1;
    let offset = samples - segment - (count - 1) * stride;
    (0..count).map(|i| (offset + i * stride, segment)).collect()
}

/// Refits `model`'s weights from `start` on `memory`; `model` is left holding `start`.
/// `None` when the memory holds less than one stretch or nothing better was found.
pub(super) fn refit(
    model: &mut AnyModel,
    memory: &RecentMemory,
    settings: &RefitSettings,
    start: &[f64],
) -> Option<Refit> {
    let (inputs, outputs) = memory.flat();
    let objective = Objective {
        inputs: &inputs,
        outputs: &outputs,
        stretches: stretches(memory.len(), settings.segment, settings.washout),
        washout: settings.washout,
        mu: settings.mu,
        anchor: start,
        frozen: match settings.part {
            RefitPart::NotRecurrent => model.recurrent_ranges().unwrap_or_default(),
            RefitPart::All | RefitPart::Affine => Vec::new(),
        },
        directions: match settings.part {
            RefitPart::Affine => model.affine_directions(),
            RefitPart::All | RefitPart::NotRecurrent => None,
        },
    };
    if objective.stretches.is_empty() {
        return None;
    }
    let mut workspace = Workspace::new();
    let found = minimise(model, &mut workspace, &objective, settings.iterations);
    let _ = model.set_params(start);
    let (variables, loss_before, loss_after) = found.ok()??;
    let theta = objective.weights(&variables);
    model.set_params(&theta).ok()?;
    let state = model.simulate(&model.initial_state(), &inputs).ok()?.final_state;
    let _ = model.set_params(start);
    Some(Refit { theta, state, loss_before, loss_after })
}

/// L-BFGS with a strong Wolfe line search from the objective's start; the best variables and
/// the objective before and after, `None` when no step lowered it.
fn minimise(
    model: &mut dyn RecurrentModel,
    workspace: &mut Workspace,
    objective: &Objective<'_>,
    iterations: usize,
) -> Result<Option<(Vec<f64>, f64, f64)>, ModelError> {
    let start = objective.start();
    let (first, gradient) = objective.at(model, workspace, &start)?;
    let mut point = LbfgsPoint { theta: start, value: first, gradient };
    let mut lbfgs = Lbfgs::new(10);
    for _ in 0..iterations {
        if !lbfgs.iterate(&mut point, 20, |trial| objective.at(model, workspace, trial).ok()) {
            break;
        }
    }
    Ok((point.value < first).then_some((point.theta, first, point.value)))
}
