//! The arrival cost of an extended Kalman filter on the weights, ‖Θ − Θ*‖²_{P⁻¹}
//! (see [`crate::adaptation::ArrivalCost`]): P starts at I/μ, absorbs every window's
//! Gauss-Newton information at the weights in force, and forgets, so that past windows keep
//! pinning the directions they identified while the drift can still be followed.

use super::{readout_len, PriorState, WindowPrior};
use crate::adaptation::arrival::{solve_with_arrival_cost, ArrivalCost};
use crate::adaptation::checkpoint::{fits, AdapterCheckpoint, CheckpointMismatch};
use crate::adaptation::config::{invalid, SettingsError};
use crate::adaptation::problem::{ProblemError, WindowProblem};
use crate::adaptation::solver::{LevenbergMarquardt, SolveOutcome};
use crate::models::{AnyModel, RecurrentModel};
use nalgebra::DMatrix;

/// How P forgets after each window: P ← (1 − ρ) P / λ + q I + ρ P₀.
#[derive(Debug, Clone, Copy)]
pub(super) struct Forgetting {
    /// λ, in (0, 1].
    pub(super) forgetting: f64,
    /// q, >= 0.
    pub(super) process_noise: f64,
    /// ρ, in [0, 1).
    pub(super) relaxation: f64,
}

/// The arrival-cost prior and its covariance.
#[derive(Debug)]
pub(super) struct ArrivalCostPrior {
    mu: f64,
    forgetting: Forgetting,
    cost: ArrivalCost,
}

impl ArrivalCostPrior {
    /// P₀ = I/μ for `model`, the readout's entries (U_y, b_y of the LSTM and GRU) scaled by
    /// `readout_scale`.
    ///
    /// # Errors
    /// [`SettingsError`] for a `readout_scale` other than 1 on a family without a separate
    /// readout.
    pub(super) fn new(
        mu: f64,
        forgetting: Forgetting,
        readout_scale: f64,
        model: &AnyModel,
    ) -> Result<Self, SettingsError> {
        let n = model.n_params();
        let readout = match readout_len(model) {
            Some(len) => len,
            None if readout_scale == 1.0 => 0,
            None => {
                return Err(invalid(
                    "prior.readout_scale",
                    format!("readout_scale applies to the LSTM and GRU, not the {}", model.family()),
                ))
            }
        };
        let mut variance = vec![1.0 / mu; n];
        variance[n - readout..].iter_mut().for_each(|v| *v *= readout_scale);
        Ok(Self { mu, forgetting, cost: ArrivalCost::with_variance(variance) })
    }
}

impl WindowPrior for ArrivalCostPrior {
    /// The diagonal weights the problem carries (for its export); the solve uses P instead.
    fn weights(&self) -> Vec<f64> {
        vec![self.mu; self.cost.initial_variance.len()]
    }

    fn solve(
        &mut self,
        solver: &mut LevenbergMarquardt,
        model: &mut AnyModel,
        problem: &WindowProblem,
    ) -> Result<SolveOutcome, ProblemError> {
        solve_with_arrival_cost(&solver.settings, model, problem, &self.cost)
    }

    fn absorb(&mut self, model: &AnyModel, problem: &WindowProblem) {
        if let Ok(j) = model.window_jacobian(&problem.initial_state, &problem.inputs) {
            let Forgetting { forgetting, process_noise, relaxation } = self.forgetting;
            let _ = self.cost.absorb(&j.d_theta, forgetting, process_noise, relaxation);
        }
    }

    fn save(&self, checkpoint: &mut AdapterCheckpoint) {
        checkpoint.arrival_covariance = Some(self.cost.covariance.transpose().as_slice().to_vec());
    }

    fn check(&self, checkpoint: &AdapterCheckpoint) -> Result<(), CheckpointMismatch> {
        PriorState::ArrivalCovariance.refuse_others(checkpoint)?;
        let n = self.cost.covariance.nrows();
        match &checkpoint.arrival_covariance {
            Some(p) => fits("arrival_covariance", p, n * n),
            None => Err(CheckpointMismatch("arrival_covariance is missing".into())),
        }
    }

    fn restore(&mut self, checkpoint: &AdapterCheckpoint) {
        if let Some(p) = &checkpoint.arrival_covariance {
            let n = self.cost.covariance.nrows();
            self.cost.covariance = DMatrix::from_row_slice(n, n, p);
        }
    }
}
