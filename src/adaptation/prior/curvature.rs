//! μ‖Θ − Θ*‖² plus Σ_j β F_j (Θ_j − Θ*_j)², F the diagonal of the Gauss-Newton curvature JᵀJ
//! accumulated over past windows with a forgetting factor: weights that past data pinned down
//! move less (an online form of elastic weight consolidation).

use super::{PriorState, WindowPrior};
use crate::adaptation::checkpoint::{fits, AdapterCheckpoint, CheckpointMismatch};
use crate::adaptation::problem::WindowProblem;
use crate::models::{AnyModel, RecurrentModel};

/// The curvature-weighted prior and its accumulated curvature.
#[derive(Debug)]
pub(super) struct Curvature {
    mu: f64,
    /// Strength β of the accumulated curvature.
    strength: f64,
    /// Forgetting factor of the accumulation per window.
    decay: f64,
    /// F, one value per weight, zero before the first window.
    curvature: Vec<f64>,
}

impl Curvature {
    /// The prior for `n` weights, with no curvature accumulated yet.
    pub(super) fn new(mu: f64, strength: f64, decay: f64, n: usize) -> Self {
        Self { mu, strength, decay, curvature: vec![0.0; n] }
    }
}

impl WindowPrior for Curvature {
    fn weights(&self) -> Vec<f64> {
        self.curvature.iter().map(|f| self.mu + self.strength * f).collect()
    }

    fn absorb(&mut self, model: &AnyModel, problem: &WindowProblem) {
        if let Ok(j) = model.window_jacobian(&problem.initial_state, &problem.inputs) {
            for (f, column) in self.curvature.iter_mut().zip(j.d_theta.column_iter()) {
                *f = self.decay * *f + column.norm_squared();
            }
        }
    }

    fn save(&self, checkpoint: &mut AdapterCheckpoint) {
        checkpoint.curvature = self.curvature.clone();
    }

    fn check(&self, checkpoint: &AdapterCheckpoint) -> Result<(), CheckpointMismatch> {
        PriorState::Curvature.refuse_others(checkpoint)?;
        fits("curvature", &checkpoint.curvature, self.curvature.len())
    }

    fn restore(&mut self, checkpoint: &AdapterCheckpoint) {
        self.curvature = checkpoint.curvature.clone();
    }
}
