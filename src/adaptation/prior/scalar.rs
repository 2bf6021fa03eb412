//! The paper's prior μ‖Θ − Θ*‖²: one weight for every parameter, and no memory of the windows
//! before the last but Θ* itself.

use super::WindowPrior;

/// The paper's scalar prior.
#[derive(Debug)]
pub(super) struct Scalar {
    mu: f64,
    n: usize,
}

impl Scalar {
    /// μ on each of `n` weights.
    pub(super) fn new(mu: f64, n: usize) -> Self {
        Self { mu, n }
    }
}

impl WindowPrior for Scalar {
    fn weights(&self) -> Vec<f64> {
        vec![self.mu; self.n]
    }
}
