//! A full-matrix arrival cost for networks whose outputs are nonlinear in Θ (LSTM, GRU, NNARX).
//!
//! One window has far fewer residuals than the network has weights (44 against 724 for the
//! paper's LSTM), so a window alone cannot identify Θ: the scalar prior μ‖Θ − Θ*‖² pulls every
//! unidentified direction back to the last solution, but forgets what earlier windows taught in
//! the directions this window does not excite. The arrival cost of moving-horizon estimation
//! keeps that information: the prior becomes ‖Θ − Θ*‖²_{P⁻¹}, with P the covariance of an
//! extended Kalman filter on the weights, started at P₀ (I/μ, the readout's entries optionally
//! scaled up so that the readout moves first) and, after each window,
//!
//! ```text
//! P ← P − P Jᵀ (I + J P Jᵀ)⁻¹ J P        (the window's Gauss-Newton information JᵀJ, at Θ*)
//! P ← (1 − ρ) P / λ + q I + ρ P₀           (forgetting λ, a random walk q, relaxation ρ to P₀)
//! ```
//!
//! so that directions pinned down by past data move little and the plant's drift can still be
//! followed. Only P is kept, never its inverse: both updates are rank-m or diagonal, O(n² m).
//!
//! The window problem min ‖r(Θ)‖² + (Θ − Θ̄)ᵀ P⁻¹ (Θ − Θ̄) is solved by Levenberg-Marquardt
//! with the damping scaled by the prior itself, (JᵀJ + (1 + λ) P⁻¹) δ = −g, which the Woodbury
//! identity reduces to the m × m system I + J P Jᵀ / (1 + λ). The prior's gradient P⁻¹ d
//! (d = Θ − Θ̄) is carried along the iterations from P⁻¹ δ = −(g − Jᵀ s) / (1 + λ), so P is
//! never inverted. With P = I/μ this is the scalar-prior solver's problem and step.

use super::damping::{converged, Damping, Verdict};
use super::problem::{ProblemError, WindowProblem};
use super::solver::{SolveOutcome, SolverSettings, TerminationReason};
use crate::models::{RecurrentModel, WindowJacobian, Workspace};
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

/// The covariance P of the weights that defines the arrival cost ‖Θ − Θ*‖²_{P⁻¹}.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrivalCost {
    /// P, n × n, symmetric positive definite.
    pub covariance: DMatrix<f64>,
    /// The diagonal P₀ that P starts at and relaxes back to.
    pub initial_variance: Vec<f64>,
}

impl ArrivalCost {
    /// The scalar prior's P = I/μ, for n weights.
    pub fn new(n: usize, mu: f64) -> Self {
        Self::with_variance(vec![1.0 / mu; n])
    }

    /// P = diag(`variance`): a prior that lets some weights move more than others.
    pub fn with_variance(variance: Vec<f64>) -> Self {
        Self {
            covariance: DMatrix::from_diagonal(&DVector::from_column_slice(&variance)),
            initial_variance: variance,
        }
    }

    /// Absorbs one window's Jacobian J (residuals × weights) and applies the forgetting:
    /// P ← (1 − ρ) (P⁻¹ + JᵀJ)⁻¹ / λ + q I + ρ P₀, the first part by the Woodbury identity.
    ///
    /// # Errors
    /// [`ProblemError`] if J does not fit P or the update is not finite; P is then unchanged.
    pub fn absorb(
        &mut self,
        j: &DMatrix<f64>,
        forgetting: f64,
        process_noise: f64,
        relaxation: f64,
    ) -> Result<(), ProblemError> {
        let n = self.covariance.nrows();
        if j.ncols() != n {
            return Err(ProblemError::Dimension { what: "jacobian", expected: n, found: j.ncols() });
        }
        let pjt = &self.covariance * j.transpose();
        let mut inner = j * &pjt;
        for i in 0..inner.nrows() {
            inner[(i, i)] += 1.0;
        }
        let Some(factor) = inner.cholesky() else {
            return Err(ProblemError::NotFinite("arrival cost update"));
        };
        let gain = factor.solve(&pjt.transpose());
        let mut next = &self.covariance - &pjt * gain;
        // Keep P exactly symmetric, so that rounding does not accumulate over many windows.
        for a in 0..n {
            for b in 0..a {
                let mean = 0.5 * (next[(a, b)] + next[(b, a)]);
                next[(a, b)] = mean;
                next[(b, a)] = mean;
            }
        }
        next *= (1.0 - relaxation) / forgetting;
        for (i, p0) in self.initial_variance.iter().enumerate() {
            next[(i, i)] += process_noise + relaxation * p0;
        }
        if next.iter().any(|v| !v.is_finite()) {
            return Err(ProblemError::NotFinite("arrival cost update"));
        }
        self.covariance = next;
        Ok(())
    }
}

/// The linearisation of one iterate: residuals, J, Z = P Jᵀ and G = J P Jᵀ.
struct Linearised {
    residuals: DVector<f64>,
    j: DMatrix<f64>,
    z: DMatrix<f64>,
    g: DMatrix<f64>,
}

fn linearise(
    model: &dyn RecurrentModel,
    problem: &WindowProblem,
    covariance: &DMatrix<f64>,
    workspace: &mut Workspace,
    jacobian: &mut WindowJacobian,
) -> Result<Linearised, ProblemError> {
    let mut r = Vec::new();
    problem.linearise(model, workspace, jacobian, &mut r)?;
    let j = jacobian.d_theta.clone();
    let z = covariance * j.transpose();
    let g = &j * &z;
    Ok(Linearised { residuals: DVector::from_vec(r), j, z, g })
}

/// One damped step: δ and P⁻¹δ for (JᵀJ + (1 + λ) P⁻¹) δ = −g, with g = Jᵀr + P⁻¹d and
/// P g = Z r + d; `None` if the m × m system is not positive definite.
fn step(
    lin: &Linearised,
    d: &DVector<f64>,
    md: &DVector<f64>,
    lambda: f64,
) -> Option<(DVector<f64>, DVector<f64>)> {
    let scale = 1.0 / (1.0 + lambda);
    let v = (&lin.z * &lin.residuals + d) * scale;
    let mut k = &lin.g * scale;
    for i in 0..k.nrows() {
        k[(i, i)] += 1.0;
    }
    let s = k.cholesky()?.solve(&(&lin.j * &v));
    let delta = -(v - &lin.z * &s * scale);
    let g = lin.j.transpose() * &lin.residuals + md;
    let m_delta = -(g - lin.j.transpose() * &s) * scale;
    (delta.iter().chain(m_delta.iter()).all(|x| x.is_finite())).then_some((delta, m_delta))
}

/// Minimises ‖r(Θ)‖² + (Θ − Θ̄)ᵀ P⁻¹ (Θ − Θ̄) from Θ̄ = `problem.prior` (the problem's
/// diagonal prior weights are not used); on return `model` holds the returned `theta`, and the
/// costs are in this metric.
///
/// # Errors
/// [`ProblemError`] if the problem or P does not fit the model.
pub fn solve_with_arrival_cost(
    settings: &SolverSettings,
    model: &mut dyn RecurrentModel,
    problem: &WindowProblem,
    arrival: &ArrivalCost,
) -> Result<SolveOutcome, ProblemError> {
    let clock = Instant::now();
    problem.validate(model)?;
    let n = model.n_params();
    let p = &arrival.covariance;
    if p.shape() != (n, n) {
        return Err(ProblemError::Dimension { what: "covariance", expected: n * n, found: p.len() });
    }
    let prior = DVector::from_column_slice(&problem.prior);
    let mut theta = prior.clone();
    model.set_params(theta.as_slice())?;
    let (mut workspace, mut jacobian) = (Workspace::new(), WindowJacobian::empty());
    let mut lin = linearise(model, problem, p, &mut workspace, &mut jacobian)?;
    // d = Θ − Θ̄ and md = P⁻¹ d, both zero at the start.
    let mut d = DVector::zeros(n);
    let mut md = DVector::zeros(n);
    let mut cost = lin.residuals.norm_squared();
    let cost_before = cost;
    // Damping relative to the prior: with P = I/μ, λ here is the scalar solver's λ / μ.
    let max_diag = lin.j.column_iter().map(|c| c.norm_squared()).fold(0.0, f64::max);
    let min_prior = (0..n).map(|i| 1.0 / p[(i, i)]).fold(f64::INFINITY, f64::min);
    let mut damping = Damping::new(settings.initial_damping * max_diag / min_prior);
    let mut iterations = 0;
    let mut termination = TerminationReason::MaxIterations;
    let mut trial_residuals = Vec::new();
    while iterations < settings.max_iterations {
        if settings.max_ms > 0.0 && clock.elapsed().as_secs_f64() * 1e3 > settings.max_ms {
            termination = TerminationReason::Timeout;
            break;
        }
        iterations += 1;
        let g = lin.j.transpose() * &lin.residuals + &md;
        if g.amax() < settings.gradient_tolerance {
            termination = TerminationReason::GradientConverged;
            break;
        }
        let lambda = damping.lambda();
        let Some((delta, m_delta)) = step(&lin, &d, &md, lambda) else {
            damping.no_step();
            continue;
        };
        let predicted = -g.dot(&delta) + lambda * delta.dot(&m_delta);
        let trial = &theta + &delta;
        let trial_d = &d + &delta;
        let trial_md = &md + &m_delta;
        let trial_cost = match model.set_params(trial.as_slice()) {
            Ok(()) => problem
                .residuals(model, &mut trial_residuals)
                .map(|()| trial_residuals.iter().map(|v| v * v).sum::<f64>() + trial_d.dot(&trial_md))
                .unwrap_or(f64::INFINITY),
            Err(_) => f64::INFINITY,
        };
        match damping.judge(cost, trial_cost, predicted) {
            Verdict::Accept { decrease } => {
                theta = trial;
                d = trial_d;
                md = trial_md;
                cost = trial_cost;
                if let Some(reason) = converged(settings, decrease, cost, delta.norm(), theta.norm()) {
                    termination = reason;
                    break;
                }
                if iterations < settings.max_iterations {
                    lin = linearise(model, problem, p, &mut workspace, &mut jacobian)?;
                }
            }
            Verdict::Reject => {}
            Verdict::GiveUp => {
                termination = TerminationReason::NoProgress;
                break;
            }
        }
    }
    model.set_params(theta.as_slice())?;
    Ok(SolveOutcome {
        theta: theta.as_slice().to_vec(),
        cost_before,
        cost_after: cost,
        iterations,
        termination,
        seconds: clock.elapsed().as_secs_f64(),
    })
}
