//! The full information of past windows as the prior matrix of the ESN's readout,
//! M ← λ (M + ΦᵀΦ) + (1 − λ) μ I from μ I: the arrival cost of recursive least squares with
//! forgetting, which remembers all past data instead of only the last solution. The ESN's
//! update is linear in its weights, so this is exact and solved in closed form.

use super::{PriorState, WindowPrior};
use crate::adaptation::checkpoint::{fits, AdapterCheckpoint, CheckpointMismatch};
use crate::adaptation::config::{invalid, AdapterConfig, SettingsError};
use crate::adaptation::problem::{ProblemError, WindowProblem};
use crate::adaptation::readout::{reservoir_features, solve_readout_with_information};
use crate::adaptation::robust::WindowLoss;
use crate::adaptation::solver::{LevenbergMarquardt, SolveOutcome};
use crate::models::{AnyModel, Family, RecurrentModel};
use nalgebra::DMatrix;

/// The information prior and its matrix.
#[derive(Debug)]
pub(super) struct Information {
    mu: f64,
    /// Forgetting factor λ per window.
    decay: f64,
    /// Number of weights, the readout's rows of `features` each.
    n: usize,
    /// Features of the readout, the reservoir's states and a constant.
    features: usize,
    /// M, features × features; `None` until the first window starts it at μ I.
    matrix: Option<DMatrix<f64>>,
}

impl Information {
    /// The prior for an ESN `model`, with forgetting factor `decay`.
    ///
    /// # Errors
    /// [`SettingsError`] for a family without a linear readout, or a loss that weighs the
    /// window's residuals (the matrix accumulates unweighted windows).
    pub(super) fn new(config: &AdapterConfig, decay: f64, model: &AnyModel) -> Result<Self, SettingsError> {
        if model.family() != Family::Esn {
            return Err(invalid("prior", "the information prior needs a linear readout (the ESN family)"));
        }
        if config.loss != WindowLoss::Squared {
            return Err(invalid(
                "loss",
                "the information prior accumulates unweighted windows; use the squared loss with it",
            ));
        }
        Ok(Self { mu: config.mu, decay, n: model.n_params(), features: model.n_states() + 1, matrix: None })
    }
}

impl WindowPrior for Information {
    fn weights(&self) -> Vec<f64> {
        vec![self.mu; self.n]
    }

    /// Solves against M, then lets M absorb the window's features: the information is the
    /// data's, whether the update is put in force or not.
    fn solve(
        &mut self,
        _solver: &mut LevenbergMarquardt,
        model: &mut AnyModel,
        problem: &WindowProblem,
    ) -> Result<SolveOutcome, ProblemError> {
        let phi = reservoir_features(model, problem)?;
        let features = phi.ncols();
        let (mu, decay) = (self.mu, self.decay);
        let information = self.matrix.get_or_insert_with(|| DMatrix::identity(features, features) * mu);
        let outcome = solve_readout_with_information(model, problem, &phi, information)?;
        *information = (&*information + phi.transpose() * &phi) * decay
            + DMatrix::identity(features, features) * ((1.0 - decay) * mu);
        Ok(outcome)
    }

    fn save(&self, checkpoint: &mut AdapterCheckpoint) {
        checkpoint.information = self.matrix.as_ref().map(|m| m.transpose().as_slice().to_vec());
    }

    fn check(&self, checkpoint: &AdapterCheckpoint) -> Result<(), CheckpointMismatch> {
        PriorState::Information.refuse_others(checkpoint)?;
        match &checkpoint.information {
            Some(m) => fits("information", m, self.features * self.features),
            None => Ok(()),
        }
    }

    fn restore(&mut self, checkpoint: &AdapterCheckpoint) {
        let features = self.features;
        self.matrix = checkpoint.information.as_ref().map(|m| DMatrix::from_row_slice(features, features, m));
    }
}
