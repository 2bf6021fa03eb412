//! The whole sweep: Table III's rows over the grid for each prior and loss asked for, the
//! adapter's default setting beside them, the naive and retrained baselines, the forgetting
//! trade-off and, if asked, the stationary plants.

use super::drift::{DriftExperiment, Unadapted};
use super::error::SweepError;
use super::forgetting::{forgetting_rows, Forgetting};
use super::row::{SweepRow, DEFAULT_LABEL};
use super::run::AdaptationRun;
use super::settings::TUNED;
use super::stationary::{has_stationary_plants, stationary_rows, StationaryRow};
use crate::adaptation::{AdapterConfig, PriorWeighting, WindowLoss};
use crate::data::OutputErrors;
use serde::Serialize;

/// μ of the naive row: re-tuning with (almost) no prior.
const NAIVE_MU: f64 = 1e-8;

/// What to run beyond the paper's rows.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlan {
    /// The (μ, N) pairs of every prior, in order ([`super::PAPER_GRID`] for the paper's).
    pub grid: Vec<(f64, usize)>,
    /// Priors beyond the paper's scalar one, each run over the whole grid, in this order.
    pub priors: Vec<PriorWeighting>,
    /// Huber's threshold: if set, the scalar prior and each of `priors` run over the grid
    /// again under Huber's loss.
    pub huber: Option<f64>,
    /// Also run every row on the stationary plants.
    pub stationary: bool,
}

/// The sweep's tables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// Table II.
    pub unadapted: Unadapted,
    /// Table III, the adapter's default setting last.
    pub rows: Vec<SweepRow>,
    /// Re-tuning with μ ≈ 0.
    pub naive: SweepRow,
    /// A model trained from scratch on the drifted plant, on the drift-validation sequences.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub retrained: Option<OutputErrors>,
    /// The forgetting trade-off.
    pub forgetting: Vec<Forgetting>,
    /// Every row on the stationary plants, if asked for.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stationary: Vec<StationaryRow>,
}

/// The tables and the runs the figures draw.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// The tables.
    pub report: SweepReport,
    /// The run of the paper's tuned (μ, N) = (0.1, 10), when the grid has it.
    pub tuned: Option<AdaptationRun>,
    /// The row with the lowest error after the drift, labelled, and its run; `None` when that
    /// is the tuned run, which the figures draw anyway.
    pub best: Option<(String, AdaptationRun)>,
}

/// The lowest-error row seen so far, for the tracking figure.
struct Best {
    avg: f64,
    run: Option<(String, AdaptationRun)>,
}

impl Best {
    fn keep(&mut self, row: &SweepRow, run: &AdaptationRun, is_tuned: bool) {
        if row.mse.avg < self.avg {
            self.avg = row.mse.avg;
            let label = format!("{}, μ = {}, N = {}", row.label(), row.mu, row.n);
            self.run = (!is_tuned).then(|| (label, run.clone()));
        }
    }
}

/// Runs `plan` on `experiment`; its retrained model, if it has one, is scored beside the rows.
///
/// # Errors
/// [`SweepError`] if a setting is invalid, the model cannot run, or the stationary plants are
/// asked of a plant that has none.
pub fn run_sweep(experiment: &DriftExperiment, plan: &SweepPlan) -> Result<SweepOutcome, SweepError> {
    if plan.stationary {
        // Refused before the long runs rather than after them.
        has_stationary_plants(experiment.system())?;
    }
    let unadapted = experiment.unadapted()?;
    let mut rows = Vec::new();
    let mut tuned = None;
    let mut best = Best { avg: f64::INFINITY, run: None };
    for &(mu, n) in &plan.grid {
        let (row, run) = experiment.row(mu, n, PriorWeighting::Scalar, WindowLoss::Squared)?;
        let is_tuned = (mu, n) == TUNED;
        best.keep(&row, &run, is_tuned);
        if is_tuned {
            tuned = Some(run);
        }
        rows.push(row);
    }
    for prior in &plan.priors {
        for &(mu, n) in &plan.grid {
            let (row, run) = experiment.row(mu, n, prior.clone(), WindowLoss::Squared)?;
            best.keep(&row, &run, false);
            rows.push(row);
        }
    }
    if let Some(k) = plan.huber {
        for prior in [PriorWeighting::Scalar].iter().chain(&plan.priors) {
            for &(mu, n) in &plan.grid {
                let (row, run) = experiment.row(mu, n, prior.clone(), WindowLoss::huber(k))?;
                best.keep(&row, &run, false);
                rows.push(row);
            }
        }
    }
    // The service's default beside the paper's settings.
    let (row, run) = experiment.scored(DEFAULT_LABEL, AdapterConfig::default())?;
    best.keep(&row, &run, false);
    rows.push(row);
    let naive = experiment.row(NAIVE_MU, 10, PriorWeighting::Scalar, WindowLoss::Squared)?.0;
    let retrained = experiment.retrained().cloned();
    let forgetting = forgetting_rows(experiment)?;
    let stationary = if plan.stationary { stationary_rows(experiment, &rows)? } else { Vec::new() };
    let report = SweepReport { unadapted, rows, naive, retrained, forgetting, stationary };
    Ok(SweepOutcome { report, tuned, best: best.run })
}
