//! The forgetting trade-off: the adapter fed only a narrow band of inputs, scored on the full
//! range. A weak prior fits the band and forgets the rest; a strong one keeps what the offline
//! training found.

use super::drift::DriftExperiment;
use super::error::SweepError;
use super::samples::scenario_samples;
use crate::adaptation::{PriorWeighting, WindowLoss};
use crate::data::OutputErrors;
use crate::scenario::Scenario;
use serde::Serialize;

/// The weights μ of the forgetting rows, at N = 10.
pub const FORGETTING_MU: [f64; 4] = [0.01, 0.1, 1.0, 10.0];

/// The fraction of each input's range, around its midpoint, that the narrow band keeps.
const NARROW_FRACTION: f64 = 0.2;

/// One μ fed the full-range and the narrow-band excitation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Forgetting {
    /// μ.
    pub mu: f64,
    /// N.
    #[serde(rename = "N")]
    pub n: usize,
    /// Fed the full-range excitation.
    pub mse_full_range_data: OutputErrors,
    /// Fed only inputs within 20 % of their range around the midpoint.
    pub mse_narrow_data: OutputErrors,
}

/// The forgetting rows of `experiment`, one per μ of [`FORGETTING_MU`], each scored on the
/// drift-validation sequences.
///
/// # Errors
/// [`SweepError`] if the settings are invalid or the model cannot run.
pub fn forgetting_rows(experiment: &DriftExperiment) -> Result<Vec<Forgetting>, SweepError> {
    let scenario = experiment.scenario();
    let narrow =
        Scenario { excitation: Some(scenario.excitation().narrowed(NARROW_FRACTION)), ..scenario.clone() };
    let narrow_samples = scenario_samples(&narrow);
    let n = 10;
    FORGETTING_MU
        .iter()
        .map(|&mu| {
            let config = experiment.config(mu, n, PriorWeighting::Scalar, WindowLoss::Squared);
            Ok(Forgetting {
                mu,
                n,
                mse_full_range_data: experiment
                    .after_drift(&experiment.adapt(experiment.samples(), &config)?.adapted)?,
                mse_narrow_data: experiment
                    .after_drift(&experiment.adapt(&narrow_samples, &config)?.adapted)?,
            })
        })
        .collect()
}
