//! The prior of the window problem, the term that keeps Θ near Θ* (eq. 2's μ‖Θ − Θ*‖² and the
//! forms that refine it), together with what it needs besides: the way its problem is solved
//! and the state it carries from window to window. Each form is one file behind
//! [`WindowPrior`], so the adapter's window reads as the paper's steps — weigh, solve, keep —
//! and a new prior is one new file and one line in [`build`].
//!
//! * `scalar`: the paper's μ‖Θ − Θ*‖², solved by Levenberg-Marquardt or, for the ESN, in
//!   closed form.
//! * `split_readout`: its own weight μ_y for the linear output layer.
//! * `curvature`: μ plus the accumulated Gauss-Newton curvature of past windows.
//! * `information`: the ESN's full information matrix of past windows (recursive least squares).
//! * `arrival_cost`: the covariance of an extended Kalman filter on the weights.

mod arrival_cost;
mod curvature;
mod information;
mod scalar;
mod split_readout;

use super::checkpoint::{AdapterCheckpoint, CheckpointMismatch};
use super::config::{AdapterConfig, PriorWeighting, SettingsError};
use super::problem::{ProblemError, WindowProblem};
use super::readout::solve_readout;
use super::solver::{LevenbergMarquardt, SolveOutcome};
use crate::models::{AnyModel, Family, RecurrentModel};

/// One form of the window problem's prior, with its solve and its state between windows.
pub(super) trait WindowPrior: std::fmt::Debug + Send + Sync {
    /// The weight of each (Θ_j − Θ*_j)² in the window problem, before the noise-following
    /// prior scales them all.
    fn weights(&self) -> Vec<f64>;

    /// Solves the window problem from Θ* (`problem.prior`); on return `model` holds the
    /// solution. The diagonal prior's problem is a weighted least-squares one: the ESN's in
    /// closed form, the other families' by Levenberg-Marquardt.
    ///
    /// # Errors
    /// [`ProblemError`] if the problem does not fit the model.
    fn solve(
        &mut self,
        solver: &mut LevenbergMarquardt,
        model: &mut AnyModel,
        problem: &WindowProblem,
    ) -> Result<SolveOutcome, ProblemError> {
        solve_least_squares(solver, model, problem)
    }

    /// Learns from a solved window, whether its update was put in force or not; `model` holds
    /// the weights in force. A window the prior cannot learn from leaves it as it was.
    fn absorb(&mut self, _model: &AnyModel, _problem: &WindowProblem) {}

    /// Writes the state it carries into the checkpoint (nothing for a memoryless prior).
    fn save(&self, _checkpoint: &mut AdapterCheckpoint) {}

    /// Checks that the checkpoint's prior state fits this prior; changes nothing, so that a
    /// refused checkpoint leaves the adapter as it was.
    ///
    /// # Errors
    /// [`CheckpointMismatch`] naming the part that does not fit.
    fn check(&self, checkpoint: &AdapterCheckpoint) -> Result<(), CheckpointMismatch> {
        PriorState::None.refuse_others(checkpoint)
    }

    /// Takes its state from a checkpoint that [`WindowPrior::check`] accepted.
    fn restore(&mut self, _checkpoint: &AdapterCheckpoint) {}
}

/// The prior the settings name, for `model`.
///
/// # Errors
/// [`SettingsError`] when the prior does not fit the model or the other settings.
pub(super) fn build(config: &AdapterConfig, model: &AnyModel) -> Result<Box<dyn WindowPrior>, SettingsError> {
    let (mu, n) = (config.mu, model.n_params());
    Ok(match config.prior {
        PriorWeighting::Scalar => Box::new(scalar::Scalar::new(mu, n)),
        PriorWeighting::SplitReadout { readout_mu } => {
            Box::new(split_readout::SplitReadout::new(mu, readout_mu, model))
        }
        PriorWeighting::Curvature { strength, decay } => {
            Box::new(curvature::Curvature::new(mu, strength, decay, n))
        }
        PriorWeighting::Information { decay } => {
            Box::new(information::Information::new(config, decay, model)?)
        }
        PriorWeighting::ArrivalCost { forgetting, process_noise, relaxation, readout_scale } => {
            let forgetting = arrival_cost::Forgetting { forgetting, process_noise, relaxation };
            Box::new(arrival_cost::ArrivalCostPrior::new(mu, forgetting, readout_scale, model)?)
        }
    })
}

/// The diagonal prior's window problem, solved: the ESN's readout in closed form, the other
/// families' weights by Levenberg-Marquardt from Θ*.
fn solve_least_squares(
    solver: &mut LevenbergMarquardt,
    model: &mut AnyModel,
    problem: &WindowProblem,
) -> Result<SolveOutcome, ProblemError> {
    if model.family() == Family::Esn {
        solve_readout(model, problem)
    } else {
        solver.solve(model, problem, &problem.prior)
    }
}

/// Number of readout weights (U_y, b_y), the last of the parameter vector, for the families
/// whose output is a linear map of the hidden state: the LSTM (of h, half its state) and the GRU.
pub(super) fn readout_len(model: &AnyModel) -> Option<usize> {
    match model.family() {
        Family::Lstm => Some(model.n_outputs() * (model.n_states() / 2 + 1)),
        Family::Gru => Some(model.n_outputs() * (model.n_states() + 1)),
        _ => None,
    }
}

/// Which of the checkpoint's prior fields a prior keeps its state in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PriorState {
    None,
    Curvature,
    Information,
    ArrivalCovariance,
}

impl PriorState {
    /// Refuses a checkpoint that holds the state of a prior other than this one. The curvature
    /// field is always written; checkpoints of the earlier form carry one zero per weight there
    /// whatever the prior, which [`unused_curvature`] lets through.
    fn refuse_others(self, checkpoint: &AdapterCheckpoint) -> Result<(), CheckpointMismatch> {
        let refuse = |what: &str| Err(CheckpointMismatch(format!("{what} without that prior")));
        if self != Self::Curvature && !checkpoint.curvature.is_empty() && !unused_curvature(checkpoint) {
            return Err(CheckpointMismatch(format!(
                "curvature has {} values, the model needs 0",
                checkpoint.curvature.len()
            )));
        }
        if self != Self::Information && checkpoint.information.is_some() {
            return refuse("information");
        }
        if self != Self::ArrivalCovariance && checkpoint.arrival_covariance.is_some() {
            return refuse("arrival_covariance");
        }
        Ok(())
    }
}

/// True for the curvature field of the earlier checkpoint form, written whatever the prior:
/// one zero per weight of Θ. A curvature that was accumulated is another prior's state.
fn unused_curvature(checkpoint: &AdapterCheckpoint) -> bool {
    checkpoint.curvature.len() == checkpoint.theta.len() && checkpoint.curvature.iter().all(|f| *f == 0.0)
}

#[cfg(test)]
mod tests;
