//! Section 1: the moving-horizon update's latency per model family and N (the paper's μ = 0.1,
//! and the default setting at N = 10) on the paper's drift scenario, measured as the sweep
//! measures it (the adapter's own solve clock, the default's probation included),
//! and a general-purpose L-BFGS solve of some of its windows, to show what the
//! Levenberg-Marquardt solver buys: its time and how far from the tight optimum LM stops.

use super::stats::{bar, median_p99, print_rows};
use super::Sizes;
use crate::eval::read_model;
use anyhow::{anyhow, Context, Result};
use lifelong::adaptation::{reference_solve, AdapterConfig, LevenbergMarquardt, SolverSettings};
use lifelong::experiment::{export_window, run_adaptation, scenario_samples};
use lifelong::models::{Family, RecurrentModel};
use lifelong::scenario::Scenario;
use serde::Serialize;
use std::path::Path;

/// The model files measured, in the order of the table.
const MODELS: [&str; 4] = ["models/lstm.json", "models/gru.json", "models/nnarx.json", "models/esn.json"];
/// The horizons N measured.
const HORIZONS: [usize; 3] = [5, 10, 20];
const MU: f64 = 0.1;
/// Updates start where the drift does.
const ADAPT_FROM_S: f64 = 100.0;
/// The families whose window problem LM solves (the ESN's is a closed-form readout).
const REFERENCE_FAMILIES: [Family; 3] = [Family::Lstm, Family::Gru, Family::Nnarx];
const REFERENCE_TOLERANCE: f64 = 1e-10;

/// One family at one N.
#[derive(Debug, Clone, Serialize)]
pub struct MheRow {
    /// `paper` (μ = 0.1) or `default` (the adapter's default setting).
    pub setting: &'static str,
    pub family: String,
    pub weights: u64,
    #[serde(rename = "N")]
    pub n: u64,
    pub mu: f64,
    /// `levenberg-marquardt`, or `closed-form readout` for the ESN.
    pub solver: &'static str,
    pub windows: u64,
    pub solve_ms_median: f64,
    pub solve_ms_p99: f64,
}

/// One window solved by LM and by L-BFGS from the same prior.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceRow {
    pub family: String,
    #[serde(rename = "N")]
    pub n: u64,
    /// Drift-scenario time at which the window ends [s].
    pub window_end_s: f64,
    pub lm_ms: f64,
    pub lm_iterations: u64,
    pub lm_cost: f64,
    pub lbfgs_ms: f64,
    pub lbfgs_iterations: u64,
    pub lbfgs_cost: f64,
    /// Why L-BFGS stopped (`NoProgress`: the line search found no decrease, at round-off).
    pub lbfgs_termination: String,
    /// (LM cost − L-BFGS cost) / L-BFGS cost: positive when LM stopped above the optimum found.
    pub relative_gap: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct MheFigures {
    /// Updates ran for drift-scenario times in [100 s, this).
    pub adapt_until_s: f64,
    pub rows: Vec<MheRow>,
    /// L-BFGS with strong Wolfe line search to a gradient tolerance of 1e-10.
    pub reference: Vec<ReferenceRow>,
}

impl MheFigures {
    /// The headline: LSTM, N = 10, with `setting`.
    pub fn lstm_n10_median(&self, setting: &str) -> Option<f64> {
        self.rows
            .iter()
            .find(|r| r.setting == setting && r.family == Family::Lstm.name() && r.n == 10)
            .map(|r| r.solve_ms_median)
    }
}

pub fn run(sizes: &Sizes) -> Result<MheFigures> {
    eprintln!(
        "MHE: {} families × N = {HORIZONS:?}, updates over [{ADAPT_FROM_S}, {}) s",
        MODELS.len(),
        sizes.mhe_adapt_until_s
    );
    let samples = scenario_samples(&Scenario::paper());
    let progress = bar((MODELS.len() * (HORIZONS.len() + 1)) as u64, "MHE");
    let mut rows = Vec::new();
    let mut reference = Vec::new();
    for path in MODELS {
        let file = read_model(Path::new(path))
            .context("the bench reads the shipped models: run it from the repository")?;
        let family = file.model.family();
        let settings = HORIZONS
            .map(|n| ("paper", AdapterConfig { horizon: n, mu: MU, ..AdapterConfig::paper() }))
            .into_iter()
            .chain([("default", AdapterConfig::default())]);
        for (setting, config) in settings {
            let n = config.horizon;
            progress.set_message(format!("{family} N = {n}, {setting}"));
            let run = run_adaptation(&file, &config, &samples, ADAPT_FROM_S, sizes.mhe_adapt_until_s)
                .map_err(|e| anyhow!("{path}, N = {n}, {setting}: {e}"))?;
            let times: Vec<f64> = run.updates.iter().map(|u| u.solve_ms).collect();
            let (median, p99) = median_p99(&times);
            rows.push(MheRow {
                setting,
                family: family.to_string(),
                weights: file.model.n_params() as u64,
                n: n as u64,
                mu: config.mu,
                solver: if family == Family::Esn { "closed-form readout" } else { "levenberg-marquardt" },
                windows: times.len() as u64,
                solve_ms_median: median,
                solve_ms_p99: p99,
            });
            progress.inc(1);
        }
        if REFERENCE_FAMILIES.contains(&family) {
            progress.set_message(format!("{family}: L-BFGS"));
            for &at in sizes.reference_windows_s {
                reference.push(
                    compare_window(&file, &samples, at, sizes.reference_max_iterations)
                        .with_context(|| format!("{path}: the window ending at {at} s"))?,
                );
            }
        }
    }
    progress.finish_and_clear();
    let figures = MheFigures { adapt_until_s: sizes.mhe_adapt_until_s, rows, reference };
    print(&figures);
    Ok(figures)
}

fn compare_window(
    file: &lifelong::model_file::ModelFile,
    samples: &[lifelong::adaptation::Sample],
    at: f64,
    max_iterations: usize,
) -> Result<ReferenceRow> {
    let n = 10;
    let config = AdapterConfig { horizon: n, mu: MU, ..AdapterConfig::paper() };
    let problem = export_window(file, &config, samples, ADAPT_FROM_S, at).map_err(anyhow::Error::msg)?;
    let mut model = problem.model.model.clone();
    let start = problem.problem.prior.clone();
    let lm =
        LevenbergMarquardt::new(SolverSettings::default()).solve(&mut model, &problem.problem, &start)?;
    let lbfgs = reference_solve(&mut model, &problem.problem, &start, REFERENCE_TOLERANCE, max_iterations)?;
    Ok(ReferenceRow {
        family: file.model.family().to_string(),
        n: n as u64,
        window_end_s: at,
        lm_ms: lm.seconds * 1e3,
        lm_iterations: lm.iterations as u64,
        lm_cost: lm.cost_after,
        lbfgs_ms: lbfgs.seconds * 1e3,
        lbfgs_iterations: lbfgs.iterations as u64,
        lbfgs_cost: lbfgs.cost_after,
        lbfgs_termination: format!("{:?}", lbfgs.termination),
        relative_gap: (lm.cost_after - lbfgs.cost_after) / lbfgs.cost_after,
    })
}

fn print(f: &MheFigures) {
    print_rows(
        &format!(
            "MHE update latency (the paper's μ = {MU} and the default setting, paper drift scenario, updates over [{ADAPT_FROM_S}, {}) s)",
            f.adapt_until_s
        ),
        &["setting", "family", "weights", "N", "solver", "windows", "median ms", "p99 ms"],
        &f.rows,
        |r| vec![
                r.setting.to_string(),
                r.family.clone(),
                r.weights.to_string(),
                r.n.to_string(),
                r.solver.to_string(),
                r.windows.to_string(),
                format!("{:.3}", r.solve_ms_median),
                format!("{:.3}", r.solve_ms_p99),
            ],
    );
    print_rows(
        "One window: Levenberg-Marquardt against L-BFGS on the general formulation (gradient tolerance 1e-10)",
        &["family", "N", "window end s", "LM ms", "L-BFGS ms", "L-BFGS / LM", "cost gap (LM − L-BFGS) / L-BFGS"],
        &f.reference,
        |r| vec![
                r.family.clone(),
                r.n.to_string(),
                format!("{:.0}", r.window_end_s),
                format!("{:.3} ({} it)", r.lm_ms, r.lm_iterations),
                format!("{:.1} ({} it, {})", r.lbfgs_ms, r.lbfgs_iterations, r.lbfgs_termination),
                format!("{:.0}×", r.lbfgs_ms / r.lm_ms),
                format!("{:+.2e}", r.relative_gap),
            ],
    );
}
