//! Gauss-Newton / Levenberg-Marquardt on the moves, every iterate feasible.
//!
//! Each iteration linearises the predicted outputs at the current moves z, ŷ(z + p) ≈ ŷ(z) +
//! S p with the exact sensitivities S, and solves the QP
//! min ‖e + S p‖² + ‖z + p‖²_R + μ ‖p‖² subject to the rate and level constraints of z + p,
//! by the primal active-set method of `qp`, which starts at p = 0 (z is feasible) and stays
//! feasible. The step is kept if the true cost falls (μ shrinks when the fall matches the
//! prediction), else μ grows and the iterate stays. So the solver can stop after any iteration,
//! at its budget or its deadline, with moves that break no limit.

use std::time::Instant;

use nalgebra::DVector;
use serde::Serialize;

use super::config::SolverSettings;
use super::problem::MpcProblem;
use super::qp;

/// Why a step's numerics failed; the controller then holds its last command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Failure {
    /// The state estimate or the disturbance estimate is not finite.
    NonFiniteEstimate,
    /// The prediction from the starting moves is not finite.
    NonFinitePrediction,
    /// The model refused a Jacobian evaluation.
    Model,
    /// A QP's KKT system was singular.
    SingularQp,
}

/// How a step's solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SolveStatus {
    /// An iteration lowered the cost by less than the tolerance, or none was predicted.
    Converged,
    /// The iteration budget ran out; the best feasible moves so far are used.
    IterationBudget,
    /// The time budget ran out; the best feasible moves so far are used.
    TimeBudget,
    /// The numerics failed: the last command is held.
    Failed(Failure),
}

impl SolveStatus {
    /// Short name for tables and messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::IterationBudget => "iteration_budget",
            Self::TimeBudget => "time_budget",
            Self::Failed(Failure::NonFiniteEstimate) => "failed_non_finite_estimate",
            Self::Failed(Failure::NonFinitePrediction) => "failed_non_finite_prediction",
            Self::Failed(Failure::Model) => "failed_model",
            Self::Failed(Failure::SingularQp) => "failed_singular_qp",
        }
    }

    /// True when the controller holds its last command.
    pub fn holds(self) -> bool {
        matches!(self, Self::Failed(_))
    }
}

/// The moves a solve found.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Moves z, feasible.
    pub z: Vec<f64>,
    /// J(z).
    pub cost: f64,
    /// J at the start.
    pub start_cost: f64,
    /// Gauss-Newton iterations (each one QP).
    pub iterations: usize,
    /// Active-set iterations over all QPs.
    pub qp_iterations: usize,
    /// How it ended.
    pub status: SolveStatus,
}

/// Solves `problem` from `start` (made feasible first; zero moves, holding the last command,
/// are taken instead if they cost less).
pub fn solve(problem: &MpcProblem, start: &[f64], settings: &SolverSettings) -> Solution {
    let began = Instant::now();
    let n = problem.n_variables();
    let constraints = problem.constraints();
    let mut z = problem.make_feasible(start);
    let mut cost = problem.cost(&z);
    let hold = vec![0.0; n];
    let hold_cost = problem.cost(&hold);
    if hold_cost < cost {
        (z, cost) = (hold, hold_cost);
    }
    let mut solution = Solution {
        z: Vec::new(),
        cost,
        start_cost: cost,
        iterations: 0,
        qp_iterations: 0,
        status: SolveStatus::IterationBudget,
    };
    if !cost.is_finite() {
        solution.status = SolveStatus::Failed(Failure::NonFinitePrediction);
        solution.z = z;
        return solution;
    }
    let nmv = problem.setup().n_manipulated();
    let move_weight: Vec<f64> = (0..n).map(|i| problem.setup().manipulated[i % nmv].weight).collect();
    let mut mu = settings.initial_damping;
    for iteration in 1..=settings.max_iterations {
        solution.iterations = iteration;
        let Ok((j, e, s)) = problem.linearise(&z) else {
            solution.status = SolveStatus::Failed(Failure::Model);
            break;
        };
        let mut h = s.transpose() * &s;
        let e = DVector::from_vec(e);
        let mut grad = s.transpose() * &e;
        for i in 0..n {
            h[(i, i)] += move_weight[i] + mu;
            grad[i] += move_weight[i] * z[i];
        }
        let slack: Vec<f64> = (0..constraints.h.len())
            .map(|i| (constraints.h[i] - (0..n).map(|k| constraints.g[(i, k)] * z[k]).sum::<f64>()).max(0.0))
            .collect();
        let Ok(out) = qp::solve(&h, grad.as_slice(), &constraints.g, &slack, settings.max_qp_iterations)
        else {
            solution.status = SolveStatus::Failed(Failure::SingularQp);
            break;
        };
        solution.qp_iterations += out.iterations;
        let w: Vec<f64> = z.iter().zip(&out.p).map(|(a, b)| a + b).collect();
        let linear = &e + &s * DVector::from_column_slice(&out.p);
        let predicted_cost =
            linear.norm_squared() + w.iter().zip(&move_weight).map(|(v, r)| r * v * v).sum::<f64>();
        let predicted = j - predicted_cost;
        let actual_cost = problem.cost(&w);
        let actual = j - actual_cost;
        let small = settings.tolerance * j.max(f64::MIN_POSITIVE);
        if actual > 0.0 {
            (z, cost) = (w, actual_cost);
            let ratio = if predicted > 0.0 { actual / predicted } else { 1.0 };
            if ratio > 0.75 {
                mu /= 10.0;
            } else if ratio < 0.25 {
                mu = (mu * 4.0).max(1e-9);
            }
            if actual <= small {
                solution.status = SolveStatus::Converged;
                break;
            }
        } else {
            if predicted <= small {
                solution.status = SolveStatus::Converged;
                break;
            }
            mu = (mu * 10.0).max(1e-6);
        }
        if settings.time_budget_ms.is_some_and(|t| began.elapsed().as_secs_f64() * 1e3 >= t) {
            solution.status = SolveStatus::TimeBudget;
            break;
        }
    }
    solution.z = z;
    solution.cost = cost;
    solution
}

/// A general-purpose solve of the same problem, for checking the MPC solver: a pattern search
/// on the true cost that needs no derivatives, over the levels u_{j,m} with the directions
/// that move one level or a run of consecutive levels together (which follow the box and rate
/// constraints' edges), halving the step to `tolerance`. Every trial point is checked against
/// the constraints before it is evaluated. Slow: for tests and benchmarks.
pub fn pattern_search(
    problem: &MpcProblem,
    start: &[f64],
    tolerance: f64,
    max_evaluations: usize,
) -> Solution {
    let n = problem.n_variables();
    let nmv = problem.setup().n_manipulated();
    let nc = problem.setup().moves();
    let constraints = problem.constraints();
    let mut z = problem.make_feasible(start);
    let mut cost = problem.cost(&z);
    let start_cost = cost;
    // Direction over levels: levels a..=b of input m up by one, which is +1 on move a and −1
    // on move b + 1.
    let mut directions = Vec::new();
    for m in 0..nmv {
        for a in 0..nc {
            for b in a..nc {
                let mut d = vec![0.0; n];
                d[a * nmv + m] = 1.0;
                if b + 1 < nc {
                    d[(b + 1) * nmv + m] = -1.0;
                }
                directions.push(d.clone());
                directions.push(d.iter().map(|v| -v).collect::<Vec<f64>>());
            }
        }
    }
    let mut step = 0.25;
    let mut evaluations = 0;
    let mut iterations = 0;
    while step > tolerance && evaluations < max_evaluations {
        iterations += 1;
        let mut improved = false;
        for d in &directions {
            let trial: Vec<f64> = z.iter().zip(d).map(|(a, b)| a + step * b).collect();
            if constraints.violation(&trial) > 0.0 {
                continue;
            }
            evaluations += 1;
            let c = problem.cost(&trial);
            if c < cost {
                (z, cost) = (trial, c);
                improved = true;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    let status = if step <= tolerance { SolveStatus::Converged } else { SolveStatus::IterationBudget };
    Solution { z, cost, start_cost, iterations, qp_iterations: 0, status }
}
