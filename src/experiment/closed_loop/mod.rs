//! The closed-loop experiment behind `lifelong control`: the MPC of [`control`](crate::control)
//! on a drifting simulated plant, with the unadapted model, the model adapted online inside the
//! loop, and the model retrained on the drifted plant, beside PI loops; what adaptation buys in
//! tracking.
//!
//! # Layout
//! * `scenario`: [`ControlScenario`], a closed-loop scenario file.
//! * `pi`: [`PiController`] and its tuning rule.
//! * `run`: [`run_loop`], one closed-loop run and its [`LoopTrace`].
//! * `rows`: [`ControlRow`], [`control_plans`] and [`run_plans`], the table.

#![warn(missing_docs)]

mod pi;
mod rows;
mod run;
mod scenario;

pub use pi::{tune, PiController, PiTuning, StepTest};
pub use rows::{control_plans, run_plans, score, ControlRow, RowPlan};
pub use run::{run_loop, ClosedLoopError, LoopController, LoopTrace};
pub use scenario::{ControlScenario, ControlScenarioError, Schedule};

#[cfg(test)]
mod tests;
