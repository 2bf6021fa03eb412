//! A general-purpose solve of the window problem, to measure the Levenberg-Marquardt solver
//! against: L-BFGS with a strong Wolfe line search on the full cost and its exact gradient,
//! run to a tight gradient tolerance. It knows nothing of the problem's least-squares shape.

use super::problem::{ProblemError, WindowProblem};
use super::solver::{SolveOutcome, TerminationReason};
use crate::models::{RecurrentModel, WindowJacobian, Workspace};
use crate::training::{wolfe_line_search, Lbfgs};
use std::time::Instant;

/// Cost and gradient of the window problem at `theta`.
fn cost_and_gradient(
    model: &mut dyn RecurrentModel,
    problem: &WindowProblem,
    theta: &[f64],
    workspace: &mut Workspace,
    jacobian: &mut WindowJacobian,
) -> Option<(f64, Vec<f64>)> {
    model.set_params(theta).ok()?;
    let mut r = Vec::new();
    problem.linearise(model, workspace, jacobian, &mut r).ok()?;
    let cost = r.iter().map(|v| v * v).sum::<f64>() + problem.prior_cost(theta);
    let rv = nalgebra::DVector::from_column_slice(&r);
    let jr = jacobian.d_theta.tr_mul(&rv);
    let grad = (0..theta.len())
        .map(|j| 2.0 * (jr[j] + problem.prior_weights[j] * (theta[j] - problem.prior[j])))
        .collect();
    cost.is_finite().then_some((cost, grad))
}

/// Minimises the window cost from `start` by L-BFGS until the gradient's largest component is
/// below `gradient_tolerance` or `max_iterations` pass.
///
/// # Errors
/// [`ProblemError`] if the problem does not fit the model.
pub fn reference_solve(
    model: &mut dyn RecurrentModel,
    problem: &WindowProblem,
    start: &[f64],
    gradient_tolerance: f64,
    max_iterations: usize,
) -> Result<SolveOutcome, ProblemError> {
    let clock = Instant::now();
    problem.validate(model)?;
    let (mut workspace, mut jacobian) = (Workspace::new(), WindowJacobian::empty());
    let mut theta = start.to_vec();
    let (mut f, mut g) = cost_and_gradient(model, problem, &theta, &mut workspace, &mut jacobian)
        .ok_or(ProblemError::NotFinite("start"))?;
    let cost_before = f;
    let mut lbfgs = Lbfgs::new(30);
    let mut termination = TerminationReason::MaxIterations;
    let mut iterations = 0;
    while iterations < max_iterations {
        if g.iter().fold(0.0f64, |m, v| m.max(v.abs())) < gradient_tolerance {
            termination = TerminationReason::GradientConverged;
            break;
        }
        iterations += 1;
        let d = lbfgs.direction(&g);
        let at = |step: f64| theta.iter().zip(&d).map(|(t, di)| t + step * di).collect::<Vec<f64>>();
        let found = wolfe_line_search(f, &g, &d, 30, |step| {
            cost_and_gradient(model, problem, &at(step), &mut workspace, &mut jacobian)
        });
        let Some(step) = found else {
            termination = TerminationReason::NoProgress;
            break;
        };
        let next = at(step.step);
        lbfgs.push(
            next.iter().zip(&theta).map(|(a, b)| a - b).collect(),
            step.gradient.iter().zip(&g).map(|(a, b)| a - b).collect(),
        );
        (theta, f, g) = (next, step.value, step.gradient);
    }
    model.set_params(&theta)?;
    Ok(SolveOutcome {
        theta,
        cost_before,
        cost_after: f,
        iterations,
        termination,
        seconds: clock.elapsed().as_secs_f64(),
    })
}
