//! `lifelong sweep`: the paper's drift experiment: Table II (unadapted), Table III (adapted, for
//! each μ and N), the baselines, the forgetting trade-off, Figures 5 and 6, and the tracking
//! error over the run.

use crate::error_table::{cells, header, rule};
use crate::eval::read_model;
use crate::plants::{check_system, shipped_model};
use crate::plot::{adaptation_figures, line_chart, log_line_chart, Curve, BEST, MODEL, TUNED};
use crate::retrained::{Retrained, RetrainedCache};
use crate::simulate::{read_scenario, read_toml};
use crate::suite::run_suite;
use anyhow::{Context, Result};
use clap::Args;
use lifelong::adaptation::PriorWeighting;
use lifelong::experiment::{
    run_sweep, DriftExperiment, RowSettings, SweepOutcome, SweepPlan, SweepReport, SweepRow, TrackedRun,
    Tracking, PAPER_GRID,
};
use lifelong::model_file::ModelFile;
use lifelong::observer::EstimatorConfig;
use lifelong::plant::{NamedParameters, System};
use lifelong::scenario::Scenario;
use lifelong::training::TrainingConfig;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Run the paper's drift scenario (300 s of the excitation protocol, seed 7, kA 0.336 -> 0.326
/// over t in [100, 200] s) with the adapter updating during the drift, for each (μ, N) of
/// Table III, and evaluate each adapted model on the 35 drift-validation sequences, at the
/// drift's end and at the run's end, each also over the before-drift error and the retrained
/// model's. Also: naive re-tuning (μ ≈ 0), a model retrained from scratch on drifted data, and the forgetting
/// experiment (adaptation fed only a narrow band of inputs, evaluated on the full range).
/// The dataset is regenerated in memory from the model's data seed. With `--scenario`, any
/// other drift scenario instead of the paper's; with `--suite`, a directory of them, each run
/// with the default setting and the paper's and scored with the harm ratio.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The plant: reactor2 (the default) or quadtank. It chooses the default model files and
    /// the benchmark drift; a model file given names its own plant.
    #[arg(long, value_name = "SYSTEM")]
    system: Option<System>,
    /// Model file to adapt [default: models/lstm.json; for the quadruple tank
    /// models/quadtank/lstm.json].
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// A model trained from scratch on the plant at the scenario's end, for the baseline row
    /// and every row's ratio to it [default: for the plant's benchmark drift
    /// models/lstm-retrained.json (models/quadtank/lstm-retrained.json), trained on its end;
    /// with `--scenario`, the retrained model of the scenario's end parameters from
    /// `--retrained-cache`].
    #[arg(long, value_name = "FILE", conflicts_with_all = ["suite", "no_retrained"])]
    retrained: Option<PathBuf>,
    /// Where the retrained models of `--scenario` and `--suite` are kept: an LSTM trained from
    /// scratch, as `lifelong train --model lstm` does, on the benchmark dataset of the model's
    /// data seed simulated at the scenario's end parameters (its parameters and every drift's
    /// final value). Each is kept under a key of its plant, end parameters and training
    /// settings (KEY.json, with its recipe in KEY.recipe.json), trained on first use with a
    /// progress bar (minutes each) and read back after.
    #[arg(long, value_name = "DIR", default_value = crate::retrained::DEFAULT_CACHE)]
    pub(crate) retrained_cache: PathBuf,
    /// Training settings of the retrained models (TOML, the fields of TrainingConfig in
    /// schemas/model.schema.json) instead of `lifelong train`'s defaults; other settings train
    /// and keep other models.
    #[arg(long, value_name = "FILE.toml", conflicts_with = "no_retrained")]
    pub(crate) retrain_config: Option<PathBuf>,
    /// No retrained baseline: nothing is trained or read, and the ratios to the retrained model
    /// are left out.
    #[arg(long)]
    pub(crate) no_retrained: bool,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub(crate) json: bool,
    /// A scenario file (schemas/scenario.schema.json) instead of the paper's drift: its
    /// samples, noise included, feed the adapter over its drift (or its `adapt_between_s`),
    /// and the adapted model is scored, against the noise-free plant, on the drift inputs
    /// simulated with the parameters in force at the scenario's end.
    #[arg(long, value_name = "FILE", conflicts_with = "suite")]
    scenario: Option<PathBuf>,
    /// Score every scenario file of DIR (sorted by name) with the default setting, the
    /// paper's and each `--setting`: one row per scenario and setting, with the unadapted and
    /// adapted error after the drift, the reduction, the ratio to the before-drift error and
    /// to the retrained model, both again at the drift's end (the weights in force then), the
    /// solve median and the harm ratio (the worst, over the run scored every 5 s, of the
    /// adapted model's error over the unadapted model's). A last table gives each setting
    /// over the whole suite: its drift runs at 95 %, the geometric mean of their adapted over
    /// unadapted error, its worst runs, and the windows it put in force on the plants that do
    /// not drift.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["rows", "curvature", "readout_mu", "information", "arrival", "huber", "stationary", "figures", "adapt_until"]
    )]
    suite: Option<PathBuf>,
    /// With `--suite`: another adapter setting to score, a TOML file of the adapter's
    /// settings (the `[adapter]` table of a service's file, schemas/adapter-service.schema.json),
    /// labelled by its file name. Repeatable.
    #[arg(long = "setting", value_name = "FILE", requires = "suite")]
    pub(crate) settings: Vec<PathBuf>,
    /// With `--suite`: run every scenario once per seed of this list instead of once with its
    /// own, each seed drawing the scenario's excitation and noise afresh, e.g. `7,8,9,10`.
    /// The rows carry their seed, and a second table gives each scenario's worst seed: one
    /// draw of the inputs can make a setting look safer or better than it is; the last table
    /// then spans every seed, which is what settings are compared on.
    #[arg(long, value_name = "SEED,...", value_delimiter = ',', requires = "suite")]
    pub(crate) seeds: Vec<u64>,
    /// Instead of the paper's grid, these (μ, N) pairs, e.g. `0.1:10,0.02:10`.
    #[arg(long, value_name = "MU:N,...", value_delimiter = ',', value_parser = parse_pair)]
    rows: Vec<(f64, usize)>,
    /// Also run every row with the curvature-weighted prior of this strength β.
    #[arg(long, value_name = "BETA")]
    curvature: Option<f64>,
    /// Also run every row with the split readout prior: μ for the recurrent weights, this
    /// weight μ_y for the readout (LSTM, GRU).
    #[arg(long, value_name = "MU_Y")]
    readout_mu: Option<f64>,
    /// Also run every row with the information prior of this forgetting factor (ESN only).
    #[arg(long, value_name = "DECAY")]
    information: Option<f64>,
    /// Also run every row with the arrival-cost prior (an extended Kalman filter's covariance of
    /// the weights, any family) of this forgetting factor λ per window.
    #[arg(long, value_name = "LAMBDA")]
    arrival: Option<f64>,
    /// Random-walk variance q added to the arrival cost's covariance per window.
    #[arg(long, default_value_t = 0.0, value_name = "Q")]
    process_noise: f64,
    /// Fraction ρ of the way the arrival cost's covariance returns to I/μ per window.
    #[arg(long, default_value_t = 0.0, value_name = "RHO")]
    relaxation: f64,
    /// Factor on the arrival cost's initial variance for the readout weights (LSTM, GRU).
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    readout_scale: f64,
    /// Also run every row, with the paper's prior and each prior asked for, under Huber's loss:
    /// residuals beyond K times their running median size count linearly, so that a few
    /// samples the model cannot explain do not drag every weight towards them.
    #[arg(long, value_name = "K")]
    huber: Option<f64>,
    /// Also run every row on three plants that do not drift while it adapts: no drift at all
    /// (scored on the test split, against the unadapted before-drift error), kA at its drifted
    /// value from t = 0 and kA stepped to it at 100 s (both scored on the drift split). This
    /// separates what adapting costs a model that is already right from what it gains.
    #[arg(long)]
    stationary: bool,
    /// Forgetting factor of the accumulated curvature, per window.
    #[arg(long, default_value_t = 0.99)]
    decay: f64,
    /// Updates run until UNTIL seconds instead of the scenario's end of drift (the paper
    /// adapts during the drift only, [100, 200) s).
    #[arg(long, value_name = "UNTIL")]
    adapt_until: Option<f64>,
    /// State estimate at each window's start: `open-loop` (the model run with the weights in
    /// force), `kalman` (extended Kalman filter on the model) or `lstm-gates` (the Terzi et al.
    /// observer, LSTM only).
    #[arg(long, default_value = "open-loop", value_parser = parse_estimator)]
    estimator: EstimatorConfig,
    /// Window length W ≥ N in samples (overlapping windows); default W = N, the paper's.
    #[arg(long)]
    window: Option<usize>,
    /// Solver iteration budget per window.
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Write Figures 5 and 6 (xA2, xB2 on drift sequence 0: unadapted, tuned with μ = 0.1 and
    /// N = 10, ground truth), the kA drift, and the tracking error (tracking.png: the error of
    /// the weights in force at each time against the plant as it is then, for the unadapted
    /// model, the tuned one and the best row) into DIR.
    #[arg(long, value_name = "DIR")]
    figures: Option<PathBuf>,
}

impl SweepArgs {
    /// The model file adapted.
    pub(crate) fn model_path(&self) -> PathBuf {
        self.model.clone().unwrap_or_else(|| shipped_model(self.system.unwrap_or_default(), "lstm"))
    }

    /// The cache of retrained models, training with `--retrain-config`'s settings.
    pub(crate) fn retrained_cache(&self) -> Result<RetrainedCache> {
        let training = match &self.retrain_config {
            Some(path) => {
                let config: TrainingConfig = read_toml(path)?;
                config
                    .validate()
                    .with_context(|| format!("{}: invalid training settings", path.display()))?;
                config
            }
            None => TrainingConfig::default(),
        };
        Ok(RetrainedCache::new(&self.retrained_cache, training))
    }

    /// The retrained baseline of `scenario` (`--scenario`'s, or the benchmark's when there is
    /// none): the file given, the shipped one for the benchmark, the cache's otherwise.
    fn retrained(&self, file: &ModelFile, system: System, scenario: &Scenario) -> Result<Option<Retrained>> {
        if self.no_retrained {
            return Ok(None);
        }
        let given = self
            .retrained
            .clone()
            .or_else(|| self.scenario.is_none().then(|| shipped_model(system, "lstm-retrained")));
        match given {
            Some(path) if path.exists() || self.retrained.is_some() => {
                Ok(Some(Retrained { file: read_model(&path)?, path }))
            }
            Some(path) => {
                eprintln!("note: {} not found, no retrained baseline", path.display());
                Ok(None)
            }
            None => Ok(Some(self.retrained_cache()?.model(scenario, file.provenance.data_seed)?)),
        }
    }

    /// The settings every row shares.
    fn row_settings(&self) -> RowSettings {
        RowSettings {
            estimator: self.estimator.clone(),
            window: self.window,
            max_iterations: self.max_iterations,
        }
    }

    /// The rows to run: the grid, the priors beyond the paper's in a fixed order, Huber's loss.
    fn plan(&self) -> SweepPlan {
        let priors = [
            self.curvature.map(|strength| PriorWeighting::Curvature { strength, decay: self.decay }),
            self.readout_mu.map(|readout_mu| PriorWeighting::SplitReadout { readout_mu }),
            self.information.map(|decay| PriorWeighting::Information { decay }),
            self.arrival.map(|forgetting| PriorWeighting::ArrivalCost {
                forgetting,
                process_noise: self.process_noise,
                relaxation: self.relaxation,
                readout_scale: self.readout_scale,
            }),
        ];
        SweepPlan {
            grid: if self.rows.is_empty() { PAPER_GRID.to_vec() } else { self.rows.clone() },
            priors: priors.into_iter().flatten().collect(),
            huber: self.huber,
            stationary: self.stationary,
        }
    }
}

fn parse_estimator(text: &str) -> Result<EstimatorConfig, String> {
    match text {
        "open-loop" => Ok(EstimatorConfig::OpenLoop),
        "kalman" => Ok(EstimatorConfig::Kalman(Default::default())),
        "lstm-gates" => Ok(EstimatorConfig::LstmGates(Default::default())),
        other => Err(format!("unknown estimator '{other}' (open-loop, kalman, lstm-gates)")),
    }
}

fn parse_pair(text: &str) -> Result<(f64, usize), String> {
    let (mu, n) = text.split_once(':').ok_or_else(|| format!("'{text}' is not MU:N"))?;
    let mu: f64 = mu.trim().parse().map_err(|_| format!("'{mu}' is not a number"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("'{n}' is not a whole number"))?;
    Ok((mu, n))
}

/// The sweep's tables, with what they were run on.
#[derive(Debug, Serialize)]
struct Report<'a> {
    model: String,
    /// The scenario's name, when it is not the paper's.
    #[serde(skip_serializing_if = "Option::is_none")]
    scenario: Option<String>,
    /// The retrained model's file, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    retrained_model: Option<String>,
    #[serde(flatten)]
    tables: &'a SweepReport,
}

pub fn run(args: SweepArgs) -> Result<()> {
    let file = read_model(&args.model_path())?;
    let system = check_system(&file, args.system)?;
    if let Some(dir) = &args.suite {
        return run_suite(&args, &file, dir);
    }
    let scenario = match &args.scenario {
        Some(path) => read_scenario(path)?,
        None => Scenario::benchmark(system),
    };
    let retrained = args.retrained(&file, system, &scenario)?;
    let mut experiment =
        DriftExperiment::new(&file, system, scenario, args.adapt_until, args.row_settings())?;
    if let Some(retrained) = &retrained {
        experiment = experiment.with_retrained(&retrained.file)?;
    }
    let outcome = run_sweep(&experiment, &args.plan())?;
    if let Some(dir) = &args.figures {
        write_figures(dir, &experiment, &outcome)?;
    }
    let report = Report {
        model: args.model_path().display().to_string(),
        scenario: args.scenario.is_some().then(|| experiment.scenario().name.clone()),
        retrained_model: retrained.map(|r| r.path.display().to_string()),
        tables: &outcome.report,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_tables(&report);
    }
    Ok(())
}

fn print_tables(report: &Report) {
    let r = report.tables;
    println!("Table II: unadapted ({})", report.model);
    let e = &r.unadapted.before;
    println!("| scenario | {} |\n| --- | {} |", header(e), rule(e));
    println!("| before drift | {} |", cells(&r.unadapted.before));
    println!("| after drift | {} |", cells(&r.unadapted.after));
    println!(
        "\nTable III: adapted during the drift, evaluated on the drift-validation sequences (MSE [1e-5])"
    );
    let drift_end = r.rows.first().and_then(|row| row.ends.as_ref()).map_or(0.0, |ends| ends.drift_end_s);
    println!(
        "(at the run's end; × before: over the unadapted error before the drift, × retrained: over the retrained model's; the same at the drift's end, {drift_end} s)"
    );
    println!(
        "| prior | μ | N | solve median [ms] | solve p99 [ms] | accepted | guarded | {} | × before | × retrained | drift's end: avg | × before | × retrained |",
        header(e)
    );
    println!(
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | {} | ---: | ---: | ---: | ---: | ---: |",
        rule(e)
    );
    for row in r.rows.iter().chain([&r.naive]) {
        println!(
            "| {} | {} | {} | {:.3} | {:.3} | {}/{} | {} | {} | {} |",
            row.label(),
            row.mu,
            row.n,
            row.solve_ms_median,
            row.solve_ms_p99,
            row.accepted,
            row.updates,
            row.guarded,
            cells(&row.mse),
            end_cells(row)
        );
    }
    if let Some(e) = &r.retrained {
        println!(
            "| retrained from scratch on the plant at the scenario's end | | | | | | | {} | | | | | |",
            cells(e)
        );
    }
    println!("\nForgetting: adaptation fed only inputs within 20 % of their range, evaluated on the full range (N = 10)");
    println!("| μ | data | {} |\n| ---: | --- | {} |", header(e), rule(e));
    for f in &r.forgetting {
        println!("| {} | full range | {} |", f.mu, cells(&f.mse_full_range_data));
        println!("| {} | narrow band | {} |", f.mu, cells(&f.mse_narrow_data));
    }
    if !r.stationary.is_empty() {
        crate::stationary::print_table(&r.stationary, &r.unadapted.before);
    }
}

/// A row's ratios at the run's end and at the drift's end; empty where there is no figure.
fn end_cells(row: &SweepRow) -> String {
    let ratio = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:.2}"));
    let Some(ends) = &row.ends else { return " | | | |".into() };
    format!(
        "{} | {} | {:.2} | {:.2} | {}",
        ratio(row.ratio_to_before),
        ratio(ends.ratio_to_retrained),
        ends.adapted_at_drift_end.avg * 1e5,
        ends.ratio_to_before_at_drift_end,
        ratio(ends.ratio_to_retrained_at_drift_end)
    )
}

/// Figures 5 and 6 of the tuned run, the drift of kA and the tracking figure, into `dir`.
fn write_figures(dir: &Path, experiment: &DriftExperiment, outcome: &SweepOutcome) -> Result<()> {
    let tuned_label = "tuned (μ = 0.1, N = 10)";
    if let Some(tuned) = &outcome.tuned {
        let (unadapted, sequence) = (experiment.file(), &experiment.drift_sequences()[0]);
        for path in
            adaptation_figures(dir, "adapted_drift_000", unadapted, &tuned.adapted, tuned_label, sequence)?
        {
            eprintln!("wrote {}", path.display());
        }
        let plant = experiment.scenario().plant();
        let ka: Vec<(f64, f64)> = (0..=3000)
            .map(|k| plant.sample_time(k))
            .map(|t| (t, plant.parameters_at(t).get_named("kA").unwrap_or(f64::NAN)))
            .collect();
        let path = dir.join("ka_drift.png");
        let curve = [Curve { label: "kA".into(), color: MODEL, dashed: false, points: ka }];
        line_chart(&path, "Drift of kA", "t [s]", "kA [1/s]", &curve)?;
        eprintln!("wrote {}", path.display());
    } else {
        eprintln!("note: (μ, N) = (0.1, 10) is not among the rows, so Figures 5 and 6 are not drawn");
    }
    let mut followed = Vec::new();
    if let Some(tuned) = &outcome.tuned {
        followed.push(TrackedRun { label: tuned_label.into(), updates: &tuned.updates });
    }
    if let Some((label, run)) = &outcome.best {
        followed.push(TrackedRun { label: format!("best: {label}"), updates: &run.updates });
    }
    write_tracking(dir, &experiment.tracking(&followed)?, &followed)
}

/// The tracking figure: each model's error against the plant as it is at each time, and the
/// same figures at a few times on stderr.
fn write_tracking(dir: &Path, tracking: &Tracking, runs: &[TrackedRun]) -> Result<()> {
    let points = |errors: &[f64]| tracking.times.iter().copied().zip(errors.iter().copied()).collect();
    let mut curves = vec![Curve {
        label: "unadapted".into(),
        color: MODEL,
        dashed: true,
        points: points(&tracking.unadapted),
    }];
    for ((run, errors), color) in runs.iter().zip(&tracking.runs).zip([TUNED, BEST]) {
        curves.push(Curve { label: run.label.clone(), color, dashed: false, points: points(errors) });
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path = dir.join("tracking.png");
    log_line_chart(
        &path,
        "Error against the plant of the moment (35 drift-validation inputs)",
        "t [s]",
        "average MSE [1e-5]",
        &curves,
    )?;
    eprintln!("wrote {}", path.display());
    for t in [150.0, 200.0, 250.0, 300.0] {
        let Some(i) = tracking.times.iter().position(|&s| (s - t).abs() < 1e-9) else { continue };
        let others: Vec<String> =
            runs.iter().zip(&tracking.runs).map(|(run, e)| format!("{} {:.2}", run.label, e[i])).collect();
        eprintln!("tracking at {t} s: unadapted {:.2}, {}", tracking.unadapted[i], others.join(", "));
    }
    Ok(())
}
