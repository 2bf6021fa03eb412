//! The open-loop estimate: run the model, ignore the measurements.

use super::StateEstimator;
use crate::models::RecurrentModel;

/// x̂⁺ = f(x̂, u): what the adapter did before it had an observer, and the reference every
/// observer is compared with. It converges only as fast as the model forgets its initial
/// state, and with a model that differs from the plant it follows the model, not the plant.
#[derive(Debug, Clone, Default)]
pub struct OpenLoop {
    state: Vec<f64>,
    next: Vec<f64>,
}

impl OpenLoop {
    /// An estimator at the model's initial state.
    pub fn new(model: &dyn RecurrentModel) -> Self {
        let mut estimator = Self::default();
        estimator.reset(model);
        estimator
    }
}

impl StateEstimator for OpenLoop {
    fn name(&self) -> &'static str {
        "open_loop"
    }

    fn reset(&mut self, model: &dyn RecurrentModel) {
        self.state = model.initial_state();
        self.next = vec![0.0; self.state.len()];
    }

    fn update(&mut self, model: &dyn RecurrentModel, u: &[f64], _y_measured: &[f64]) {
        model.step(&self.state, u, &mut self.next);
        std::mem::swap(&mut self.state, &mut self.next);
    }

    fn state(&self) -> &[f64] {
        &self.state
    }

    fn set_state(&mut self, x: &[f64]) {
        self.state.copy_from_slice(x);
    }
}
