//! The moving-horizon weight update of the paper (Section II, eq. 2): every N samples, the
//! weights that best explain the last window while staying near the previous weights.
//!
//! # Layout
//! * `problem`: [`WindowProblem`], one window's data, cost, residuals and Jacobian.
//! * `solver`: [`LevenbergMarquardt`], Gauss-Newton with damping in residual space.
//! * `config`: [`AdapterConfig`], horizon, μ, prior form, warm-up, guard, solver settings.
//! * `adapter`: [`Adapter`], the state machine fed sample by sample.

mod adapter;
mod config;
mod problem;
mod solver;

pub use adapter::{Adapter, AdapterCounters, Sample, SampleRejection, Update};
pub use config::{AdapterConfig, PriorWeighting};
pub use problem::{ProblemError, WindowProblem};
pub use solver::{LevenbergMarquardt, SolveOutcome, SolverSettings, TerminationReason};

#[cfg(test)]
mod tests;
