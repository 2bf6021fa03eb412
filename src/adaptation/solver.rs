//! Levenberg-Marquardt for the window problem, in the space of the residuals.
//!
//! The window has (N + 1)·n_y residuals (44 for N = 10 and four outputs) and the model
//! hundreds of weights (724 for the paper's LSTM), so the Gauss-Newton system
//! (JᵀJ + D) δ = −g, with D = diag(w) + λI, is solved through the Woodbury identity:
//!
//! ```text
//! (JᵀJ + D)⁻¹ = D⁻¹ − D⁻¹Jᵀ (I + J D⁻¹ Jᵀ)⁻¹ J D⁻¹
//! ```
//!
//! which costs one m × m Cholesky factorisation (m = number of residuals) instead of an n × n
//! one. With the paper's scalar prior, J D⁻¹ Jᵀ = JJᵀ / (μ + λ), so a change of the damping
//! λ reuses JJᵀ and costs only the small factorisation. A prior of a few distinct weights (the
//! split readout's two) does the same per weight: J D⁻¹ Jᵀ = Σ_g J_g J_gᵀ / (w_g + λ) over
//! the groups g of columns that share the weight w_g, each J_g J_gᵀ formed once per Jacobian.
//! The damping follows Nielsen's rule (`damping`).

use super::damping::{converged, Damping, Verdict};
use super::problem::{ProblemError, WindowProblem};
use crate::models::{RecurrentModel, WindowJacobian, Workspace};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::ops::Range;
use std::time::Instant;

/// Most distinct prior weights whose Gram matrices J_g J_gᵀ a solve keeps, and most runs of
/// consecutive indices they may fall on; a prior of more (the curvature-weighted one) forms
/// J D⁻¹ Jᵀ afresh at each step.
const MOST_WEIGHT_GROUPS: usize = 4;
const MOST_WEIGHT_RUNS: usize = 16;

/// Tolerances and budgets of one solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// Largest number of iterations (accepted or rejected steps).
    pub max_iterations: usize,
    /// Wall-clock budget in milliseconds; 0 = none. A budget makes results depend on the
    /// machine's speed, so the default is an iteration budget only.
    pub max_ms: f64,
    /// Stop when an accepted step lowers the cost by less than this fraction of it.
    pub cost_tolerance: f64,
    /// Stop when the step is shorter than this fraction of ‖Θ‖.
    pub step_tolerance: f64,
    /// Stop when the largest gradient component is below this.
    pub gradient_tolerance: f64,
    /// Initial damping relative to the largest diagonal entry of JᵀJ.
    pub initial_damping: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            max_iterations: 20,
            max_ms: 0.0,
            cost_tolerance: 1e-6,
            step_tolerance: 1e-9,
            gradient_tolerance: 1e-12,
            initial_damping: 1e-6,
        }
    }
}

/// Why a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TerminationReason {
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

/// The result of one solve.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveOutcome {
    /// The best weights found (the start if nothing was better).
    pub theta: Vec<f64>,
    /// J at the start.
    pub cost_before: f64,
    /// J at `theta`.
    pub cost_after: f64,
    /// Iterations (Jacobian evaluations plus rejected steps).
    pub iterations: usize,
    /// Why it ended.
    pub termination: TerminationReason,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// A Levenberg-Marquardt solver: its settings. The buffers of a solve (the window Jacobian,
/// Jᵀ, JJᵀ, the model's forward and backward passes: about 0.9 MiB for the paper's LSTM) belong
/// to the thread that solves, not to the solver, so a fleet of thousands of plants, each with
/// its own solver, holds one set per worker thread and a plant costs only its own state.
#[derive(Debug, Default, Clone)]
pub struct LevenbergMarquardt {
    /// Settings of every solve.
    pub settings: SolverSettings,
}

/// What one solve writes and reads back: kept between solves so that a solve in the real-time
/// loop allocates little. Every buffer is written in full before it is read, so what a
/// previous solve (of any model) left in it never changes a result.
#[derive(Debug, Default)]
struct SolveBuffers {
    workspace: Workspace,
    jacobian: WindowJacobian,
    jt: DMatrix<f64>,
    /// JJᵀ for a uniform prior; J_g J_gᵀ of each weight group for a grouped one.
    grams: Vec<DMatrix<f64>>,
    residuals: Vec<f64>,
    trial_residuals: Vec<f64>,
}

thread_local! {
    /// The solve buffers of this thread.
    static BUFFERS: RefCell<SolveBuffers> = RefCell::new(SolveBuffers::default());
}

impl LevenbergMarquardt {
    /// A solver with the given settings.
    pub fn new(settings: SolverSettings) -> Self {
        Self { settings }
    }

    /// Minimises the window cost starting from `start`, with `model`'s weights used as scratch;
    /// on return the model holds the returned `theta`.
    ///
    /// # Errors
    /// [`ProblemError`] if the problem does not fit the model or the start is not finite.
    pub fn solve(
        &mut self,
        model: &mut dyn RecurrentModel,
        problem: &WindowProblem,
        start: &[f64],
    ) -> Result<SolveOutcome, ProblemError> {
        BUFFERS.with_borrow_mut(|buffers| buffers.solve(&self.settings, model, problem, start))
    }
}

impl SolveBuffers {
    fn solve(
        &mut self,
        settings: &SolverSettings,
        model: &mut dyn RecurrentModel,
        problem: &WindowProblem,
        start: &[f64],
    ) -> Result<SolveOutcome, ProblemError> {
        let clock = Instant::now();
        problem.validate(model)?;
        if start.len() != model.n_params() || start.iter().any(|v| !v.is_finite()) {
            return Err(ProblemError::NotFinite("start"));
        }
        let mut theta = start.to_vec();
        model.set_params(&theta)?;
        problem.linearise(model, &mut self.workspace, &mut self.jacobian, &mut self.residuals)?;
        let mut cost = sum_squares(&self.residuals) + problem.prior_cost(&theta);
        let cost_before = cost;
        let structure = PriorStructure::of(&problem.prior_weights);
        self.refresh_gram(&structure);
        let max_diag = self.column_norms().fold(0.0, f64::max);
        let mut damping = Damping::new(settings.initial_damping * max_diag);
        let mut iterations = 0;
        let mut termination = TerminationReason::MaxIterations;
        while iterations < settings.max_iterations {
            if settings.max_ms > 0.0 && clock.elapsed().as_secs_f64() * 1e3 > settings.max_ms {
                termination = TerminationReason::Timeout;
                break;
            }
            iterations += 1;
            let g = self.half_gradient(problem, &theta);
            if g.amax() < settings.gradient_tolerance {
                termination = TerminationReason::GradientConverged;
                break;
            }
            let lambda = damping.lambda();
            let Some(delta) = self.step(problem, &g, lambda, &structure) else {
                damping.no_step();
                continue;
            };
            let predicted = -g.dot(&delta) + lambda * delta.norm_squared();
            let trial: Vec<f64> = theta.iter().zip(delta.iter()).map(|(t, d)| t + d).collect();
            let trial_cost = match model.set_params(&trial) {
                Ok(()) => problem
                    .residuals(model, &mut self.trial_residuals)
                    .map(|()| sum_squares(&self.trial_residuals) + problem.prior_cost(&trial))
                    .unwrap_or(f64::INFINITY),
                Err(_) => f64::INFINITY,
            };
            match damping.judge(cost, trial_cost, predicted) {
                Verdict::Accept { decrease } => {
                    theta = trial;
                    cost = trial_cost;
                    if let Some(reason) = converged(settings, decrease, cost, delta.norm(), norm(&theta)) {
                        termination = reason;
                        break;
                    }
                    if iterations < settings.max_iterations {
                        problem.linearise(
                            model,
                            &mut self.workspace,
                            &mut self.jacobian,
                            &mut self.residuals,
                        )?;
                        self.refresh_gram(&structure);
                    }
                }
                Verdict::Reject => {}
                Verdict::GiveUp => {
                    termination = TerminationReason::NoProgress;
                    break;
                }
            }
        }
        model.set_params(&theta)?;
        Ok(SolveOutcome {
            theta,
            cost_before,
            cost_after: cost,
            iterations,
            termination,
            seconds: clock.elapsed().as_secs_f64(),
        })
    }

    /// Squared norms of the Jacobian's columns (the diagonal of JᵀJ).
    fn column_norms(&self) -> impl Iterator<Item = f64> + '_ {
        self.jacobian.d_theta.column_iter().map(|c| c.norm_squared())
    }

    /// Keeps Jᵀ, and the Gram matrices the prior's structure reuses: JJᵀ when its weights are
    /// uniform, J_g J_gᵀ per group when they are grouped.
    fn refresh_gram(&mut self, structure: &PriorStructure) {
        let j = &self.jacobian.d_theta;
        let (m, n) = j.shape();
        if self.jt.shape() != (n, m) {
            self.jt = DMatrix::zeros(n, m);
        }
        j.transpose_to(&mut self.jt);
        let groups = match structure {
            PriorStructure::Uniform => 1,
            PriorStructure::Grouped(groups) => groups.len(),
            PriorStructure::General => 0,
        };
        self.grams.resize_with(groups.max(self.grams.len()), || DMatrix::zeros(0, 0));
        for gram in &mut self.grams[..groups] {
            if gram.shape() != (m, m) {
                *gram = DMatrix::zeros(m, m);
            }
        }
        match structure {
            PriorStructure::Uniform => j.mul_to(&self.jt, &mut self.grams[0]),
            PriorStructure::Grouped(groups) => {
                for ((_, runs), gram) in groups.iter().zip(&mut self.grams) {
                    gram.fill(0.0);
                    for run in runs {
                        let (from, len) = (run.start, run.len());
                        gram.gemm(1.0, &j.columns(from, len), &self.jt.rows(from, len), 1.0);
                    }
                }
            }
            PriorStructure::General => {}
        }
    }

    /// g = Jᵀ r + W (Θ − Θ̄), half the gradient of the cost.
    fn half_gradient(&self, problem: &WindowProblem, theta: &[f64]) -> DVector<f64> {
        let r = DVector::from_column_slice(&self.residuals);
        let mut g = &self.jt * r;
        for (j, gj) in g.iter_mut().enumerate() {
            *gj += problem.prior_weights[j] * (theta[j] - problem.prior[j]);
        }
        g
    }

    /// δ = −(JᵀJ + W + λI)⁻¹ g by the Woodbury identity; `None` if the small system is not
    /// positive definite (it always is in exact arithmetic).
    fn step(
        &self,
        problem: &WindowProblem,
        g: &DVector<f64>,
        lambda: f64,
        structure: &PriorStructure,
    ) -> Option<DVector<f64>> {
        let j = &self.jacobian.d_theta;
        let dinv = DVector::from_iterator(g.len(), problem.prior_weights.iter().map(|w| 1.0 / (w + lambda)));
        let v = g.component_mul(&dinv);
        let mut k = match structure {
            PriorStructure::Uniform => &self.grams[0] * dinv[0],
            PriorStructure::Grouped(groups) => {
                let mut k = DMatrix::zeros(j.nrows(), j.nrows());
                for ((weight, _), gram) in groups.iter().zip(&self.grams) {
                    k += gram * (1.0 / (weight + lambda));
                }
                k
            }
            PriorStructure::General => {
                let mut scaled = self.jt.clone();
                for (mut row, d) in scaled.row_iter_mut().zip(dinv.iter()) {
                    row *= *d;
                }
                j * scaled
            }
        };
        for i in 0..k.nrows() {
            k[(i, i)] += 1.0;
        }
        let s = k.cholesky()?.solve(&(j * &v));
        let correction = (&self.jt * s).component_mul(&dinv);
        let delta = -(v - correction);
        delta.iter().all(|d| d.is_finite()).then_some(delta)
    }
}

/// How the prior's weights fall on Θ, which decides what of J D⁻¹ Jᵀ a solve can form once per
/// Jacobian and reuse for every damping λ.
#[derive(Debug, Clone, PartialEq)]
enum PriorStructure {
    /// One weight for all of Θ: J D⁻¹ Jᵀ = JJᵀ / (w + λ).
    Uniform,
    /// A few distinct weights, each with the runs of Θ's indices that carry it.
    Grouped(Vec<(f64, Vec<Range<usize>>)>),
    /// Too many distinct weights to keep a Gram matrix for each.
    General,
}

impl PriorStructure {
    fn of(weights: &[f64]) -> Self {
        if weights.windows(2).all(|w| w[0] == w[1]) {
            return Self::Uniform;
        }
        let mut groups: Vec<(f64, Vec<Range<usize>>)> = Vec::new();
        let (mut start, mut runs) = (0, 0);
        for end in 1..=weights.len() {
            if end < weights.len() && weights[end] == weights[start] {
                continue;
            }
            runs += 1;
            if runs > MOST_WEIGHT_RUNS {
                return Self::General;
            }
            let weight = weights[start];
            match groups.iter().position(|(w, _)| *w == weight) {
                Some(group) => groups[group].1.push(start..end),
                None if groups.len() < MOST_WEIGHT_GROUPS => {
                    groups.push((weight, std::iter::once(start..end).collect()))
                }
                None => return Self::General,
            }
            start = end;
        }
        Self::Grouped(groups)
    }
}

fn sum_squares(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

fn norm(v: &[f64]) -> f64 {
    sum_squares(v).sqrt()
}

#[cfg(test)]
mod tests {
    use super::PriorStructure;

    #[test]
    fn a_prior_of_a_few_weights_is_grouped_by_weight_and_one_of_many_is_not() {
        assert_eq!(PriorStructure::of(&[0.1; 5]), PriorStructure::Uniform);
        let grouped = PriorStructure::of(&[2.0, 2.0, 0.5, 2.0, 0.5, 0.5]);
        let expected = vec![(2.0, vec![0..2, 3..4]), (0.5, vec![2..3, 4..6])];
        assert_eq!(grouped, PriorStructure::Grouped(expected));
        let many: Vec<f64> = (0..6).map(f64::from).collect();
        assert_eq!(PriorStructure::of(&many), PriorStructure::General);
        let alternating: Vec<f64> = (0..40).map(|i| f64::from(i % 2)).collect();
        assert_eq!(PriorStructure::of(&alternating), PriorStructure::General, "too many runs");
    }
}
