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
use std::time::Instant;

/// Smallest prior weight used, so that μ = 0 (naive re-tuning) stays solvable.
const MIN_WEIGHT: f64 = 1e-12;

/// Solves the window problem of an ESN exactly; on return `model` holds the solution.
///
/// # Errors
/// [`ProblemError`] if the problem does not fit the model.
pub fn solve_readout(
    model: &mut dyn RecurrentModel,
    problem: &WindowProblem,
) -> Result<SolveOutcome, ProblemError> {
    let clock = Instant::now();
    problem.validate(model)?;
    let (nx, nu, ny) = (model.n_states(), model.n_inputs(), model.n_outputs());
    let features = nx + 1;
    let samples = problem.samples(model);
    if model.n_params() != ny * features {
        return Err(ProblemError::Dimension {
            what: "readout",
            expected: ny * features,
            found: model.n_params(),
        });
    }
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
        let innovation = y - &phi * &prior;
        let mut scaled = phi.clone();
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
    if theta.iter().any(|v| !v.is_finite()) {
        return Err(ProblemError::NotFinite("readout solution"));
    }
    model.set_params(&theta)?;
    let cost_after = problem.cost(model)?;
    Ok(SolveOutcome {
        theta,
        cost_before,
        cost_after,
        iterations: 1,
        termination: TerminationReason::ClosedForm,
        seconds: clock.elapsed().as_secs_f64(),
    })
}
