//! One row of Table III: an adapter setting run on the drift, its solve times and update
//! counts, and the adapted model's error on the drift-validation sequences.

use super::run::AdaptationRun;
use super::scoring::EndRatios;
use crate::adaptation::{AdapterConfig, PriorWeighting, WindowLoss};
use crate::data::OutputErrors;
use crate::stats::percentiles;
use serde::Serialize;

/// The label of the row of the adapter's default setting, which names its own loss.
pub const DEFAULT_LABEL: &str = "default";

/// One adapted configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// The prior's name ([`prior_label`]), or [`DEFAULT_LABEL`].
    pub prior: &'static str,
    /// The paper's squared residuals, or Huber's loss.
    pub loss: WindowLoss,
    /// μ.
    pub mu: f64,
    /// N.
    #[serde(rename = "N")]
    pub n: usize,
    /// Median window solve (ms).
    pub solve_ms_median: f64,
    /// 99th percentile of the window solves (ms).
    pub solve_ms_p99: f64,
    /// Windows solved.
    pub updates: usize,
    /// Updates put in force.
    pub accepted: usize,
    /// Updates the stability guard shrank or refused.
    pub guarded: usize,
    /// After adaptation, on the drift-validation sequences.
    pub mse: OutputErrors,
    /// Its average over the unadapted error before the drift (rows of the scenario's runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_to_before: Option<f64>,
    /// The adapted model at the drift's end and at the run's end, as ratios (rows of the
    /// scenario's runs).
    #[serde(flatten)]
    pub ends: Option<EndRatios>,
    /// The settings it ran with.
    #[serde(skip)]
    pub config: AdapterConfig,
}

impl SweepRow {
    /// The row of `run`, made with `config` and labelled `label`, whose adapted model has the
    /// error `mse`.
    pub fn new(label: &'static str, config: AdapterConfig, run: &AdaptationRun, mse: OutputErrors) -> Self {
        let times: Vec<f64> = run.updates.iter().map(|u| u.solve_ms).collect();
        let [solve_ms_median, solve_ms_p99] = percentiles(&times, [0.5, 0.99]);
        Self {
            prior: label,
            loss: config.loss,
            mu: config.mu,
            n: config.horizon,
            solve_ms_median,
            solve_ms_p99,
            updates: run.updates.len(),
            accepted: run.updates.iter().filter(|u| u.accepted).count(),
            guarded: run.updates.iter().filter(|u| u.guarded).count(),
            mse,
            ratio_to_before: None,
            ends: None,
            config,
        }
    }

    /// The prior's name, with the loss when it is not the paper's; `naive` for μ ≈ 0.
    pub fn label(&self) -> String {
        if self.prior == DEFAULT_LABEL {
            return DEFAULT_LABEL.into();
        }
        let prior = if self.mu < 1e-6 { "naive" } else { self.prior };
        match self.loss {
            WindowLoss::Huber { .. } => format!("{prior} + Huber"),
            WindowLoss::Squared => prior.to_string(),
        }
    }
}

/// A prior's name in the tables.
pub fn prior_label(prior: &PriorWeighting) -> &'static str {
    match prior {
        PriorWeighting::Scalar => "scalar",
        PriorWeighting::SplitReadout { .. } => "split readout",
        PriorWeighting::Curvature { .. } => "curvature",
        PriorWeighting::Information { .. } => "information",
        PriorWeighting::ArrivalCost { .. } => "arrival cost",
    }
}
