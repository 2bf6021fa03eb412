//! The moving-horizon weight update of the paper (Section II, eq. 2): every N samples, the
//! weights that best explain the last window while staying near the previous weights.
//!
//! # Layout
//! * `problem`: [`WindowProblem`], one window's data, cost, residuals and Jacobian.
//! * `problem_file`: [`WindowProblemFile`], a standalone problem with its model.
//! * `solver`: [`LevenbergMarquardt`], Gauss-Newton with damping in residual space.
//! * `damping`: the damping schedule and step tests both Levenberg-Marquardt solvers share.
//! * `config`: [`AdapterConfig`], horizon, μ, prior form, warm-up, guard, solver settings.
//! * `switch`: how a settings table that is on by default is written (left out, `false`, a table).
//! * `adapter`: [`Adapter`], the state machine fed sample by sample.
//! * `checkpoint`: [`AdapterCheckpoint`], its whole state, to resume it.
//! * `prior`: the window problem's prior in each of its forms, behind one interface that owns
//!   its solve and its state between windows.
//! * `arrival`: [`ArrivalCost`], a full-matrix prior from past windows, and its solver.
//! * `readout`: [`solve_readout`], the ESN's update in closed form.
//! * `robust`: [`WindowLoss`], the paper's squared residuals or Huber's loss.
//! * `noise`: [`NoiseFollowing`], a prior that grows with the measurement noise.
//! * `gate`: the validation gate, which puts an update in force only if it predicts the
//!   windows before it at least as well.
//! * `probation`: the default's alternative to the gate: updates follow the plant on a line of
//!   their own, and a copy of it goes into force once it predicted the windows after it
//!   significantly better than the weights in force.
//! * `refit`: [`RefitSettings`], a memory of the last samples and a refit on it, handed to
//!   probation's line every few windows.
//! * `reference`: [`reference_solve`], a general-purpose L-BFGS solve to compare against.

mod adapter;
mod arrival;
mod checkpoint;
mod config;
mod damping;
mod gate;
mod noise;
mod prior;
mod probation;
mod problem;
mod problem_file;
mod readout;
mod reference;
mod refit;
mod robust;
mod solver;
mod switch;

pub use adapter::{Adapter, AdapterCounters, RefitRecord, Sample, SampleRejection, Update};
pub use arrival::{solve_with_arrival_cost, ArrivalCost};
pub use checkpoint::{AdapterCheckpoint, CheckpointMismatch};
pub use config::{AdapterConfig, GateSettings, Preset, PriorWeighting, SettingsError};
pub use gate::{GateState, GateStretch};
pub use noise::{white_noise_variance, NoiseFollowing};
pub use probation::{ProbationSettings, ProbationState, Trial};
pub use problem::{ProblemError, WindowProblem};
pub use problem_file::{ProblemFileError, WindowProblemFile, PROBLEM_FORMAT_VERSION};
pub use readout::{reservoir_features, solve_readout, solve_readout_with_information};
pub use reference::reference_solve;
pub use refit::{MemoryState, RefitPart, RefitSettings};
pub use robust::WindowLoss;
pub use solver::{LevenbergMarquardt, SolveOutcome, SolverSettings, TerminationReason};

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_arrival;
#[cfg(test)]
mod tests_gate;
#[cfg(test)]
mod tests_probation;
#[cfg(test)]
mod tests_refit;
#[cfg(test)]
mod tests_robust;
#[cfg(test)]
mod tests_split_readout;
