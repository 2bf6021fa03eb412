//! Model predictive control on a recurrent plant model: the use the adapted model is kept
//! accurate for.
//!
//! At each sample the controller estimates the model's state with an estimator of
//! [`observer`](crate::observer) on the weights in force, corrects the predictions by a filtered
//! output-disturbance estimate d̂ (offset-free tracking, switchable), and chooses the moves of
//! the manipulated inputs over the horizon by Gauss-Newton / Levenberg-Marquardt on the exact
//! input sensitivities of the model, each iteration a small QP solved by a primal active-set
//! method. Box and rate limits are linear constraints on the moves and every iterate satisfies
//! them, so a solve stopped by its budget still gives a command within the limits; a solve whose
//! numerics fail holds the last command and says why. New weights from the adapter are taken at
//! a step boundary with the state estimate carried over, optionally only if they explain the
//! last samples at least as well.
//!
//! The problem (`problem`) in the model's normalised units, with x_0 = x̂_k:
//!
//! min_z Σ_{i=1}^{Np} ‖ŷ_i + d̂ − r‖²_Q + Σ_{j=0}^{Nc−1} ‖Δu_j‖²_R
//! s.t. x_{i+1} = f(x_i, u_i), ŷ_i = g(x_i), u_i = u_{k−1} + Σ_{j: s_j ≤ i} Δu_j (move
//! blocking), lo ≤ u_i ≤ hi, |Δu_j| ≤ δ on the manipulated inputs; the other inputs held.
//!
//! # Layout
//! * `config`: [`ControlConfig`], the section by signal name, and [`ControlSetup`], validated.
//! * `problem`: [`MpcProblem`], one step's cost, constraints and sensitivities.
//! * `qp`: the primal active-set QP of a Gauss-Newton iteration.
//! * `solver`: [`solve`], the Gauss-Newton loop, its [`SolveStatus`], and [`pattern_search`],
//!   a derivative-free solve of the same problem to check it against.
//! * `swap`: [`Offer`], [`SwapCounters`] and the check window of a model swap.
//! * `controller`: [`Controller`], one [`Command`] per sample.
//! * `error`: [`ControlError`].

#![warn(missing_docs)]

mod config;
mod controller;
mod error;
mod problem;
mod qp;
mod solver;
mod swap;

#[cfg(test)]
mod tests;

pub use config::{
    ControlConfig, ControlSetup, ControlledOutput, Dither, ManipulatedInput, SolverSettings, SwapSettings,
};
pub use controller::{limit_command, Command, Controller, StepProblem};
pub use error::ControlError;
pub use problem::{Constraints, MpcProblem};
pub use solver::{pattern_search, solve, Failure, Solution, SolveStatus};
pub use swap::{Offer, SwapCounters};
