//! The paper's prior with its own weight for the linear output layer:
//! μ‖Θ_rec − Θ*_rec‖² + μ_y‖Θ_y − Θ*_y‖². A drift of the plant's parameters is mostly a change of
//! what the hidden state means for the outputs, so a nearly free readout follows it while a
//! strong μ keeps the dynamics the offline training found.

use super::{readout_len, WindowPrior};
use crate::models::{AnyModel, Family, RecurrentModel};

/// The split readout prior.
#[derive(Debug)]
pub(super) struct SplitReadout {
    mu: f64,
    readout_mu: f64,
    n: usize,
    /// How many of the last weights are the readout: all of the ESN's, the output layer of the
    /// LSTM and GRU, none of the NNARX's (it has no separate one).
    readout: usize,
}

impl SplitReadout {
    /// μ on the recurrent weights and μ_y = `readout_mu` on the readout of `model`.
    pub(super) fn new(mu: f64, readout_mu: f64, model: &AnyModel) -> Self {
        let n = model.n_params();
        let readout = match model.family() {
            Family::Esn => n,
            _ => readout_len(model).unwrap_or(0),
        };
        Self { mu, readout_mu, n, readout }
    }
}

impl WindowPrior for SplitReadout {
    fn weights(&self) -> Vec<f64> {
        let mut weights = vec![self.mu; self.n];
        weights[self.n - self.readout..].iter_mut().for_each(|w| *w = self.readout_mu);
        weights
    }
}
