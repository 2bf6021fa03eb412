//! `lifelong sweep`: the paper's drift experiment: Table II (unadapted), Table III (adapted, for
//! each μ and N), the baselines, the forgetting trade-off, Figures 5 and 6, and the tracking
//! error over the run.

use crate::error_table::{cells, header, rule};
use crate::eval::read_model;
use crate::plants::{check_system, shipped_model};
use crate::plot::{adaptation_figures, line_chart, log_line_chart, Curve, BEST, MODEL, TUNED};
use crate::simulate::read_scenario;
use crate::stationary::{stationary_rows, StationaryRow};
use crate::suite::run_suite;
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::adaptation::{AdapterConfig, PriorWeighting, Sample, WindowLoss};
use lifelong::data::{generate_dataset, DatasetConfig, OutputErrors, Sequence};
use lifelong::evaluation::evaluate;
use lifelong::experiment::{
    run_adaptation, scenario_samples, track, AdaptationRun, ScenarioValidation, TrackedRun, Tracking,
};
use lifelong::model_file::ModelFile;
use lifelong::observer::EstimatorConfig;
use lifelong::plant::{NamedParameters, System};
use lifelong::scenario::Scenario;
use lifelong::stats::percentile;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Run the paper's drift scenario (300 s of the excitation protocol, seed 7, kA 0.336 -> 0.326
/// over t in [100, 200] s) with the adapter updating during the drift, for each (μ, N) of
/// Table III, and evaluate each adapted model on the 35 drift-validation sequences. Also: naive
/// re-tuning (μ ≈ 0), a model retrained from scratch on drifted data, and the forgetting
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
    /// A model trained from scratch on the drifted plant, for the baseline row [default:
    /// models/lstm-retrained.json; models/quadtank/lstm-retrained.json].
    #[arg(long, value_name = "FILE")]
    retrained: Option<PathBuf>,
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
    /// adapted error after the drift, the reduction, the ratio to the before-drift error, the
    /// solve median and the harm ratio (the worst, over the run scored every 5 s, of the
    /// adapted model's error over the unadapted model's).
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

    /// The retrained baseline's file.
    fn retrained_path(&self, system: System) -> PathBuf {
        self.retrained.clone().unwrap_or_else(|| shipped_model(system, "lstm-retrained"))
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

/// The label of the row of the adapter's default setting, which names its own loss.
const DEFAULT_LABEL: &str = "default";

/// One adapted configuration.
#[derive(Debug, Serialize)]
pub(crate) struct Row {
    pub(crate) prior: &'static str,
    /// The paper's squared residuals, or Huber's loss.
    pub(crate) loss: WindowLoss,
    pub(crate) mu: f64,
    #[serde(rename = "N")]
    pub(crate) n: usize,
    pub(crate) solve_ms_median: f64,
    pub(crate) solve_ms_p99: f64,
    pub(crate) updates: usize,
    pub(crate) accepted: usize,
    pub(crate) guarded: usize,
    /// After adaptation, on the drift-validation sequences.
    pub(crate) mse: OutputErrors,
    /// The settings it ran with.
    #[serde(skip)]
    pub(crate) config: AdapterConfig,
}

impl Row {
    /// The prior's name, with the loss when it is not the paper's.
    pub(crate) fn label(&self) -> String {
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

#[derive(Debug, Serialize)]
struct Unadapted {
    before: OutputErrors,
    after: OutputErrors,
}

#[derive(Debug, Serialize)]
struct Forgetting {
    mu: f64,
    #[serde(rename = "N")]
    n: usize,
    /// Fed the full-range excitation.
    mse_full_range_data: OutputErrors,
    /// Fed only inputs within 20 % of their range around the midpoint.
    mse_narrow_data: OutputErrors,
}

#[derive(Debug, Serialize)]
struct Report {
    model: String,
    /// The scenario's name, when it is not the paper's.
    #[serde(skip_serializing_if = "Option::is_none")]
    scenario: Option<String>,
    unadapted: Unadapted,
    rows: Vec<Row>,
    naive: Row,
    #[serde(skip_serializing_if = "Option::is_none")]
    retrained: Option<OutputErrors>,
    forgetting: Vec<Forgetting>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    stationary: Vec<StationaryRow>,
}

struct Experiment<'a> {
    file: &'a ModelFile,
    drift: &'a [Sequence],
    measure: &'a lifelong::data::Normalisation,
    washout: usize,
    /// Updates run for t in this interval [s].
    adapt_between_s: [f64; 2],
    args: &'a SweepArgs,
}

impl Experiment<'_> {
    fn config(&self, mu: f64, n: usize, prior: PriorWeighting, loss: WindowLoss) -> AdapterConfig {
        let mut config = AdapterConfig {
            horizon: n,
            mu,
            prior,
            loss,
            estimator: self.args.estimator.clone(),
            window: self.args.window.map(|w| w.max(n)),
            ..AdapterConfig::paper()
        };
        if let Some(m) = self.args.max_iterations {
            config.solver.max_iterations = m;
        }
        config
    }

    fn adapt(&self, samples: &[Sample], config: &AdapterConfig) -> Result<AdaptationRun> {
        let [from, until] = self.adapt_between_s;
        run_adaptation(self.file, config, samples, from, until).map_err(anyhow::Error::msg)
    }

    fn row(
        &self,
        samples: &[Sample],
        mu: f64,
        n: usize,
        prior: PriorWeighting,
        loss: WindowLoss,
    ) -> Result<(Row, AdaptationRun)> {
        let label = match prior {
            PriorWeighting::Scalar => "scalar",
            PriorWeighting::SplitReadout { .. } => "split readout",
            PriorWeighting::Curvature { .. } => "curvature",
            PriorWeighting::Information { .. } => "information",
            PriorWeighting::ArrivalCost { .. } => "arrival cost",
        };
        self.scored(samples, label, self.config(mu, n, prior, loss))
    }

    /// The row of `config` run on `samples`, labelled `label`.
    fn scored(
        &self,
        samples: &[Sample],
        label: &'static str,
        config: AdapterConfig,
    ) -> Result<(Row, AdaptationRun)> {
        let (mu, n, loss) = (config.mu, config.horizon, config.loss);
        let run = self.adapt(samples, &config)?;
        let mut times: Vec<f64> = run.updates.iter().map(|u| u.solve_ms).collect();
        times.sort_by(f64::total_cmp);
        let row = Row {
            prior: label,
            loss,
            mu,
            n,
            solve_ms_median: percentile(&times, 0.5),
            solve_ms_p99: percentile(&times, 0.99),
            updates: run.updates.len(),
            accepted: run.updates.iter().filter(|u| u.accepted).count(),
            guarded: run.updates.iter().filter(|u| u.guarded).count(),
            mse: evaluate(&run.adapted, self.drift, self.measure, self.washout)?,
            config,
        };
        Ok((row, run))
    }
}

pub fn run(args: SweepArgs) -> Result<()> {
    let file = read_model(&args.model_path())?;
    let system = check_system(&file, args.system)?;
    if let Some(dir) = &args.suite {
        return run_suite(&args, &file, dir);
    }
    let data = DatasetConfig::benchmark(system, file.provenance.data_seed);
    let dataset = generate_dataset(&data);
    let measure = &dataset.manifest.normalisation;
    let washout = dataset.manifest.washout_samples;
    let scenario = match &args.scenario {
        Some(path) => read_scenario(path)?,
        None => Scenario::benchmark(system),
    };
    if scenario.system != system {
        bail!("the scenario runs {}, the model is of {system}", scenario.system);
    }
    if args.stationary && system != System::Reactor2 {
        bail!("--stationary holds reactor 2's kA; it has no {system} version yet");
    }
    // For the paper's scenario these are the dataset's test and drift splits.
    let validation = ScenarioValidation::new(&scenario, &data, measure, washout);
    let (test, drift) = (&validation.before[..], &validation.after[..]);
    let [before, after] = validation.errors(&file)?;
    let unadapted = Unadapted { before, after };
    let [from, until] = validation.adapt_between_s;
    let adapt_between_s = [from, args.adapt_until.unwrap_or(until)];
    let experiment = Experiment { file: &file, drift, measure, washout, adapt_between_s, args: &args };
    let samples = scenario_samples(&scenario);

    let grid = if args.rows.is_empty() {
        vec![(0.05, 10), (0.1, 5), (0.1, 10), (0.1, 20), (0.5, 10)]
    } else {
        args.rows.clone()
    };
    let mut rows = Vec::new();
    let mut tuned = None;
    // The row with the lowest error after the drift and its run, for the tracking figure;
    // `None` while that is the tuned run, which the figure draws anyway.
    let mut best: Option<(String, AdaptationRun)> = None;
    let mut best_avg = f64::INFINITY;
    let mut keep_best = |row: &Row, run: &AdaptationRun, is_tuned: bool| {
        if row.mse.avg < best_avg {
            best_avg = row.mse.avg;
            let label = format!("{}, μ = {}, N = {}", row.label(), row.mu, row.n);
            best = (!is_tuned).then(|| (label, run.clone()));
        }
    };
    for &(mu, n) in &grid {
        let (row, run) = experiment.row(&samples, mu, n, PriorWeighting::Scalar, WindowLoss::Squared)?;
        let is_tuned = (mu, n) == (0.1, 10);
        keep_best(&row, &run, is_tuned);
        if is_tuned {
            tuned = Some(run);
        }
        rows.push(row);
    }
    // The priors beyond the paper's asked for, each over the whole grid, in this order.
    let priors = [
        args.curvature.map(|strength| PriorWeighting::Curvature { strength, decay: args.decay }),
        args.readout_mu.map(|readout_mu| PriorWeighting::SplitReadout { readout_mu }),
        args.information.map(|decay| PriorWeighting::Information { decay }),
        args.arrival.map(|forgetting| PriorWeighting::ArrivalCost {
            forgetting,
            process_noise: args.process_noise,
            relaxation: args.relaxation,
            readout_scale: args.readout_scale,
        }),
    ];
    let priors: Vec<PriorWeighting> = priors.into_iter().flatten().collect();
    for prior in &priors {
        for &(mu, n) in &grid {
            let (row, run) = experiment.row(&samples, mu, n, prior.clone(), WindowLoss::Squared)?;
            keep_best(&row, &run, false);
            rows.push(row);
        }
    }
    if let Some(k) = args.huber {
        for prior in [PriorWeighting::Scalar].iter().chain(&priors) {
            for &(mu, n) in &grid {
                let (row, run) = experiment.row(&samples, mu, n, prior.clone(), WindowLoss::huber(k))?;
                keep_best(&row, &run, false);
                rows.push(row);
            }
        }
    }
    // The service's default beside the paper's settings.
    let (row, run) = experiment.scored(&samples, DEFAULT_LABEL, AdapterConfig::default())?;
    keep_best(&row, &run, false);
    rows.push(row);
    let naive = experiment.row(&samples, 1e-8, 10, PriorWeighting::Scalar, WindowLoss::Squared)?.0;
    let retrained_path = args.retrained_path(system);
    let retrained = if retrained_path.exists() {
        Some(evaluate(&read_model(&retrained_path)?, drift, measure, washout)?)
    } else {
        eprintln!("note: {} not found, no retrained baseline", retrained_path.display());
        None
    };

    let narrow = Scenario { excitation: Some(scenario.excitation().narrowed(0.2)), ..scenario.clone() };
    let narrow_samples = scenario_samples(&narrow);
    let mut forgetting = Vec::new();
    for mu in [0.01, 0.1, 1.0, 10.0] {
        let config = experiment.config(mu, 10, PriorWeighting::Scalar, WindowLoss::Squared);
        forgetting.push(Forgetting {
            mu,
            n: 10,
            mse_full_range_data: evaluate(
                &experiment.adapt(&samples, &config)?.adapted,
                drift,
                measure,
                washout,
            )?,
            mse_narrow_data: evaluate(
                &experiment.adapt(&narrow_samples, &config)?.adapted,
                drift,
                measure,
                washout,
            )?,
        });
    }

    if let Some(dir) = &args.figures {
        if let Some(tuned) = &tuned {
            write_figures(dir, &file, &tuned.adapted, &drift[0], &scenario)?;
        } else {
            eprintln!("note: (μ, N) = (0.1, 10) is not among the rows, so Figures 5 and 6 are not drawn");
        }
        let mut followed = Vec::new();
        if let Some(tuned) = &tuned {
            followed.push(TrackedRun { label: "tuned (μ = 0.1, N = 10)".into(), updates: &tuned.updates });
        }
        if let Some((label, run)) = &best {
            followed.push(TrackedRun { label: format!("best: {label}"), updates: &run.updates });
        }
        let tracking = track(
            &file,
            &followed,
            &scenario.plant(),
            &data,
            measure,
            washout,
            [90.0, scenario.duration_s, 2.5],
        )?;
        write_tracking(dir, &tracking, &followed)?;
    }
    let stationary = if args.stationary {
        stationary_rows(&file, &rows, [test, drift], measure, washout, adapt_between_s)?
    } else {
        Vec::new()
    };
    let report = Report {
        model: args.model_path().display().to_string(),
        scenario: args.scenario.is_some().then(|| scenario.name.clone()),
        unadapted,
        rows,
        naive,
        retrained,
        forgetting,
        stationary,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_tables(&report);
    }
    Ok(())
}

fn print_tables(r: &Report) {
    println!("Table II: unadapted ({})", r.model);
    let e = &r.unadapted.before;
    println!("| scenario | {} |\n| --- | {} |", header(e), rule(e));
    println!("| before drift | {} |", cells(&r.unadapted.before));
    println!("| after drift | {} |", cells(&r.unadapted.after));
    println!(
        "\nTable III: adapted during the drift, evaluated on the drift-validation sequences (MSE [1e-5])"
    );
    println!("| prior | μ | N | solve median [ms] | solve p99 [ms] | accepted | {} |", header(e));
    println!("| --- | ---: | ---: | ---: | ---: | ---: | {} |", rule(e));
    for row in r.rows.iter().chain([&r.naive]) {
        println!(
            "| {} | {} | {} | {:.3} | {:.3} | {}/{} | {} | {} |",
            row.label(),
            row.mu,
            row.n,
            row.solve_ms_median,
            row.solve_ms_p99,
            row.accepted,
            row.updates,
            row.guarded,
            cells(&row.mse)
        );
    }
    if let Some(e) = &r.retrained {
        println!("| retrained from scratch on drifted data | | | | | | | {} |", cells(e));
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

fn write_figures(
    dir: &Path,
    unadapted: &ModelFile,
    tuned: &ModelFile,
    sequence: &Sequence,
    scenario: &Scenario,
) -> Result<()> {
    for path in
        adaptation_figures(dir, "adapted_drift_000", unadapted, tuned, "tuned (μ = 0.1, N = 10)", sequence)?
    {
        eprintln!("wrote {}", path.display());
    }
    let plant = scenario.plant();
    let ka: Vec<(f64, f64)> = (0..=3000)
        .map(|k| plant.sample_time(k))
        .map(|t| (t, plant.parameters_at(t).get_named("kA").unwrap_or(f64::NAN)))
        .collect();
    let path = dir.join("ka_drift.png");
    let curve = [Curve { label: "kA".into(), color: MODEL, dashed: false, points: ka }];
    line_chart(&path, "Drift of kA", "t [s]", "kA [1/s]", &curve)?;
    eprintln!("wrote {}", path.display());
    Ok(())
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
