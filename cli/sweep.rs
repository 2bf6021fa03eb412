//! `lifelong sweep`: the paper's drift experiment and its Tables II and III.

use crate::eval::read_model;
use anyhow::Result;
use clap::Args;
use lifelong::adaptation::{AdapterConfig, PriorWeighting};
use lifelong::data::{generate_dataset, DatasetConfig, OutputErrors, Split};
use lifelong::evaluation::evaluate;
use lifelong::experiment::{run_adaptation, scenario_samples};
use lifelong::scenario::Scenario;
use serde::Serialize;
use std::path::PathBuf;

/// Run the paper's drift scenario (300 s of the excitation protocol, kA 0.336 -> 0.326 over
/// t in [100, 200] s) with the adapter updating during the drift, for each (μ, N) of Table III,
/// and evaluate each adapted model on the drift-validation sequences. The dataset is
/// regenerated in memory from the model's data seed.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Model file to adapt.
    #[arg(long, default_value = "models/lstm.json", value_name = "FILE")]
    model: PathBuf,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
    /// Instead of the paper's grid, these (μ, N) pairs, e.g. `0.1:10,0.02:10`.
    #[arg(long, value_name = "MU:N,...", value_delimiter = ',', value_parser = parse_pair)]
    rows: Vec<(f64, usize)>,
    /// Also run every row with the curvature-weighted prior of this strength β.
    #[arg(long, value_name = "BETA")]
    curvature: Option<f64>,
    /// Forgetting factor of the accumulated curvature, per window.
    #[arg(long, default_value_t = 0.99)]
    decay: f64,
    /// Updates run for t in [100 s, UNTIL); the paper adapts during the drift only (200).
    #[arg(long, default_value_t = 200.0, value_name = "UNTIL")]
    adapt_until: f64,
    /// Solver iteration budget per window.
    #[arg(long)]
    max_iterations: Option<usize>,
}

fn parse_pair(text: &str) -> Result<(f64, usize), String> {
    let (mu, n) = text.split_once(':').ok_or_else(|| format!("'{text}' is not MU:N"))?;
    let mu: f64 = mu.trim().parse().map_err(|_| format!("'{mu}' is not a number"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("'{n}' is not a whole number"))?;
    Ok((mu, n))
}

#[derive(Debug, Serialize)]
struct Row {
    label: String,
    mu: f64,
    #[serde(rename = "N")]
    n: usize,
    solve_ms_median: f64,
    solve_ms_p99: f64,
    updates: usize,
    accepted: usize,
    mse: OutputErrors,
    mse_before_drift: OutputErrors,
}

#[derive(Debug, Serialize)]
struct Unadapted {
    before: OutputErrors,
    after: OutputErrors,
}

#[derive(Debug, Serialize)]
struct Report {
    model: String,
    unadapted: Unadapted,
    rows: Vec<Row>,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

pub fn run(args: SweepArgs) -> Result<()> {
    let file = read_model(&args.model)?;
    let dataset = generate_dataset(&DatasetConfig::paper(file.provenance.data_seed));
    let measure = &dataset.manifest.normalisation;
    let washout = dataset.manifest.washout_samples;
    let (test, drift) = (&dataset.sequences[Split::Test as usize], &dataset.sequences[Split::Drift as usize]);
    let unadapted = Unadapted {
        before: evaluate(&file, test, measure, washout)?,
        after: evaluate(&file, drift, measure, washout)?,
    };
    let scenario = Scenario::paper();
    let samples = scenario_samples(&scenario);
    let grid = if args.rows.is_empty() {
        vec![(0.05, 10), (0.1, 5), (0.1, 10), (0.1, 20), (0.5, 10)]
    } else {
        args.rows.clone()
    };
    let mut settings: Vec<(String, f64, usize, PriorWeighting)> =
        grid.iter().map(|&(mu, n)| ("scalar".to_string(), mu, n, PriorWeighting::Scalar)).collect();
    if let Some(strength) = args.curvature {
        let curvature = PriorWeighting::Curvature { strength, decay: args.decay };
        settings.extend(grid.iter().map(|&(mu, n)| ("curv".to_string(), mu, n, curvature.clone())));
    }
    if args.rows.is_empty() {
        settings.push(("naive".to_string(), 1e-8, 10, PriorWeighting::Scalar));
    }
    let mut rows = Vec::new();
    for (label, mu, n, prior) in settings {
        let mut config = AdapterConfig { horizon: n, mu, prior, ..AdapterConfig::default() };
        if let Some(m) = args.max_iterations {
            config.solver.max_iterations = m;
        }
        let run =
            run_adaptation(&file, &config, &samples, 100.0, args.adapt_until).map_err(anyhow::Error::msg)?;
        let mut times: Vec<f64> = run.updates.iter().map(|u| u.solve_ms).collect();
        times.sort_by(f64::total_cmp);
        rows.push(Row {
            label,
            mu,
            n,
            solve_ms_median: percentile(&times, 0.5),
            solve_ms_p99: percentile(&times, 0.99),
            updates: run.updates.len(),
            accepted: run.updates.iter().filter(|u| u.accepted).count(),
            mse: evaluate(&run.adapted, drift, measure, washout)?,
            mse_before_drift: evaluate(&run.adapted, test, measure, washout)?,
        });
        if !args.json {
            let r = rows.last().expect("just pushed");
            let e = r.mse.per_output().map(|v| v * 1e5);
            println!(
                "{:<6} mu {:<6} N {:<3} solve median {:.3} ms p99 {:.3} ms  accepted {}/{}  MSE[1e-5] {:.2} {:.2} {:.2} {:.2} avg {:.3}  (nominal test avg {:.3})",
                r.label, r.mu, r.n, r.solve_ms_median, r.solve_ms_p99, r.accepted, r.updates, e[0], e[1], e[2], e[3], r.mse.avg * 1e5, r.mse_before_drift.avg * 1e5
            );
        }
    }
    let report = Report { model: args.model.display().to_string(), unadapted, rows };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "unadapted: before drift avg {:.3}e-5, after drift avg {:.3}e-5",
            report.unadapted.before.avg * 1e5,
            report.unadapted.after.avg * 1e5
        );
    }
    Ok(())
}
