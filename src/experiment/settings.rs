//! The adapter settings of the sweep's rows: the paper's at each (μ, N) and prior, with the
//! few choices the sweep lets a user make for all rows at once.

use crate::adaptation::{AdapterConfig, PriorWeighting, WindowLoss};
use crate::observer::EstimatorConfig;

/// Table III's (μ, N) pairs.
pub const PAPER_GRID: [(f64, usize); 5] = [(0.05, 10), (0.1, 5), (0.1, 10), (0.1, 20), (0.5, 10)];

/// The paper's tuned (μ, N), drawn in Figures 5 and 6.
pub const TUNED: (f64, usize) = (0.1, 10);

/// What every row of the sweep shares beyond the paper's settings.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RowSettings {
    /// State estimate at each window's start.
    pub estimator: EstimatorConfig,
    /// Window length W in samples (at least N; overlapping windows); `None`: W = N, the paper's.
    pub window: Option<usize>,
    /// Solver iteration budget per window; `None`: the paper's.
    pub max_iterations: Option<usize>,
}

impl RowSettings {
    /// The paper's settings with horizon `n`, weight `mu`, `prior` and `loss`.
    pub fn config(&self, mu: f64, n: usize, prior: PriorWeighting, loss: WindowLoss) -> AdapterConfig {
        let mut config = AdapterConfig {
            horizon: n,
            mu,
            prior,
            loss,
            estimator: self.estimator.clone(),
            window: self.window.map(|w| w.max(n)),
            ..AdapterConfig::paper()
        };
        if let Some(m) = self.max_iterations {
            config.solver.max_iterations = m;
        }
        config
    }
}
