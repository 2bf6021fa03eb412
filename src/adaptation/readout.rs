//! The echo state network's update in closed form. Only its linear readout is adapted, so the
//! window's outputs are linear in Θ and the window problem is a regularised linear least
//! squares problem, decoupled per output (row i of W_out predicts output i):
//!
//! ```text
//! θ_i = θ̄_i + D_i⁻¹ Φᵀ (I + Φ D_i⁻¹ Φᵀ)⁻¹ (y_i − Φ θ̄_i),   Φ = [x_k; 1] stacked over the window
//! ```
//!
//! with D_i the prior weights of row i: one (N + 1) × (N + 1) factorisation per output instead
//! of a Jacobian and a Gauss-Newton iteration. The reservoir does not depend on Θ, so its state
//! over the window is exact given the state at the window's start.

use super::problem::{ProblemError, WindowProblem};
use super::solver::{SolveOutcome, TerminationReason};
use crate::models::RecurrentModel;
use nalgebra::{DMatrix, DVector};
use std::borrow::Cow;
use std::time::Instant;

/// Smallest prior weight used, so that μ = 0 (naive re-tuning) stays solvable.
const MIN_WEIGHT: f64 = 1e-12;

/// The reservoir's features [x_k; 1] over the window, one row per sample.
///
/// # Errors
/// [`ProblemError`] if the problem does not fit the model or the model is not a linear readout.
pub fn reservoir_features(
    model: &dyn RecurrentModel,
    problem: &WindowProblem,
) -> Result<DMatrix<f64>, ProblemError> {
    problem.validate(model)?;
    let (nx, nu, ny) = (model.n_states(), model.n_inputs(), model.n_outputs());
    let features = nx + 1;
    if model.n_params() != ny * features {
        return Err(ProblemError::Dimension {
            what: "readout",
            expected: ny * features,
            found: model.n_params(),
        });
    }
    let samples = problem.samples(model);
    let mut phi = DMatrix::<f64>::zeros(samples, features);
    let mut x = problem.initial_state.clone();
    let mut next = vec![0.0; nx];
    for k in 0..samples {
        for j in 0..nx {
            phi[(k, j)] = x[j];
        }
        phi[(k, nx)] = 1.0;
        model.step(&x, &problem.inputs[k * nu..(k + 1) * nu], &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    Ok(phi)
}

/// Solves the window problem of an ESN exactly; on return `model` holds the solution.
///
/// # Errors
/// [`ProblemError`] if the problem does not fit the model.
pub fn solve_readout(
    model: &mut dyn RecurrentModel,
    problem: &WindowProblem,
) -> Result<SolveOutcome, ProblemError> {
    let clock = Instant::now();
    let phi = reservoir_features(model, problem)?;
    let (samples, features) = phi.shape();
    let ny = model.n_outputs();
    let cost_before = problem.cost(model)?;
    let mut theta = problem.prior.clone();
    for i in 0..ny {
        let row = i * features..(i + 1) * features;
        let prior = DVector::from_column_slice(&problem.prior[row.clone()]);
        let dinv = DVector::from_iterator(
            features,
            problem.prior_weights[row.clone()].iter().map(|w| 1.0 / w.max(MIN_WEIGHT)),
        );
        let y = DVector::from_iterator(samples, (0..samples).map(|k| problem.outputs[k * ny + i]));
        // A robust loss weighs each sample's residual of this output: scale its row of Φ and y.
        let (phi, y) = match problem.residual_weights.as_slice() {
            [] => (Cow::Borrowed(&phi), y),
            weights => {
                let roots = DVector::from_fn(samples, |k, _| weights[k * ny + i].sqrt());
                let mut weighted = phi.clone();
                for (mut sample, root) in weighted.row_iter_mut().zip(roots.iter()) {
                    sample *= *root;
                }
                (Cow::Owned(weighted), y.component_mul(&roots))
            }
        };
        let innovation = y - &*phi * &prior;
        let mut scaled = phi.clone().into_owned();
        for (mut column, d) in scaled.column_iter_mut().zip(dinv.iter()) {
            column *= *d;
        }
        let mut gram = &scaled * phi.transpose();
        for k in 0..samples {
            gram[(k, k)] += 1.0;
        }
        let Some(factor) = gram.cholesky() else {
            return Err(ProblemError::NotFinite("readout system"));
        };
        let row_theta = prior + scaled.transpose() * factor.solve(&innovation);
        theta[row].copy_from_slice(row_theta.as_slice());
    }
    finish(model, theta, cost_before, clock, |model, _| problem.cost(model))
}

/// The same window problem with a full prior matrix M on every output's readout row instead of
/// the diagonal prior weights: the arrival cost of a recursive least-squares estimator, which
/// remembers every past window's information, not only the last solution. Solves
/// (ΦᵀΦ + M) θ_i = Φᵀ y_i + M θ̄_i per output.
///
/// # Errors
/// [`ProblemError`] if the problem does not fit the model or M is not positive definite.
pub fn solve_readout_with_information(
    model: &mut dyn RecurrentModel,
    problem: &WindowProblem,
    phi: &DMatrix<f64>,
    information: &DMatrix<f64>,
) -> Result<SolveOutcome, ProblemError> {
    let clock = Instant::now();
    let (samples, features) = phi.shape();
    let ny = model.n_outputs();
    if information.shape() != (features, features) {
        return Err(ProblemError::Dimension {
            what: "information",
            expected: features * features,
            found: information.len(),
        });
    }
    // Costs in this problem's own metric: residuals plus Σ_i (θ_i − θ̄_i)ᵀ M (θ_i − θ̄_i).
    let metric_cost = |model: &dyn RecurrentModel, theta: &[f64]| -> Result<f64, ProblemError> {
        let mut r = Vec::new();
        problem.residuals(model, &mut r)?;
        let mut cost: f64 = r.iter().map(|v| v * v).sum();
        for i in 0..ny {
            let d = DVector::from_iterator(
                features,
                (0..features).map(|j| theta[i * features + j] - problem.prior[i * features + j]),
            );
            cost += d.dot(&(information * &d));
        }
        Ok(cost)
    };
    let cost_before = metric_cost(model, &problem.prior)?;
    let system = phi.transpose() * phi + information;
    let Some(factor) = system.cholesky() else {
        return Err(ProblemError::NotFinite("information system"));
    };
    let mut theta = problem.prior.clone();
    for i in 0..ny {
        let row = i * features..(i + 1) * features;
        let prior = DVector::from_column_slice(&problem.prior[row.clone()]);
        let y = DVector::from_iterator(samples, (0..samples).map(|k| problem.outputs[k * ny + i]));
        let rhs = phi.transpose() * y + information * prior;
        theta[row].copy_from_slice(factor.solve(&rhs).as_slice());
    }
    finish(model, theta, cost_before, clock, |model, theta| metric_cost(model, theta))
}

/// Sets the solution on the model and reports it, with `cost` the problem's own metric.
fn finish(
    model: &mut dyn RecurrentModel,
    theta: Vec<f64>,
    cost_before: f64,
    clock: Instant,
    cost: impl Fn(&dyn RecurrentModel, &[f64]) -> Result<f64, ProblemError>,
) -> Result<SolveOutcome, ProblemError> {
    if theta.iter().any(|v| !v.is_finite()) {
        return Err(ProblemError::NotFinite("readout solution"));
    }
    model.set_params(&theta)?;
    let cost_after = cost(model, &theta)?;
    Ok(SolveOutcome {
        theta,
        cost_before,
        cost_after,
        iterations: 1,
        termination: TerminationReason::ClosedForm,
        seconds: clock.elapsed().as_secs_f64(),
    })
}
