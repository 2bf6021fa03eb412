//! `lifelong compare`: the paper's Table II for several models at once (before drift = test
//! split, after drift = drift split, unadapted), with sizes, training times and δISS residuals.
//! A dataset imported from logs has no drift split: its table has the test split alone.

use crate::dataset::LoadedDataset;
use crate::error_table::{cells, header, rule};
use crate::eval::read_model;
use anyhow::Result;
use clap::Args;
use lifelong::data::{OutputErrors, Split};
use lifelong::evaluation::evaluate;
use lifelong::models::RecurrentModel;
use serde::Serialize;
use std::path::PathBuf;

/// Table II for every given model: MSE [1e-5] of the normalised outputs before the drift (test
/// split) and after it (drift split, when the dataset has one), unadapted, plus weights, training
/// time and δISS residual.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Model files.
    #[arg(long = "model", value_name = "FILE", required = true, num_args = 1..)]
    models: Vec<PathBuf>,
    /// Dataset directory.
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Print one JSON array instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Serialize)]
struct Row {
    file: String,
    model: String,
    n_params: usize,
    training_s: f64,
    stability_residual: Option<f64>,
    before: OutputErrors,
    /// Absent for a dataset without a drift split (one imported from logs).
    #[serde(skip_serializing_if = "Option::is_none")]
    after: Option<OutputErrors>,
}

pub fn run(args: CompareArgs) -> Result<()> {
    let dataset = LoadedDataset::open(&args.data)?;
    let test = dataset.sequences(Split::Test)?;
    let drift = if dataset.has(Split::Drift) { Some(dataset.sequences(Split::Drift)?) } else { None };
    let measure = &dataset.manifest.normalisation;
    let washout = dataset.manifest.washout_samples;
    let mut rows = Vec::new();
    for path in &args.models {
        let file = read_model(path)?;
        rows.push(Row {
            file: path.display().to_string(),
            model: file.model.family().to_string(),
            n_params: file.model.n_params(),
            training_s: file.provenance.outcome.seconds,
            stability_residual: file.model.stability_residual(),
            before: evaluate(&file, &test, measure, washout)?,
            after: drift.as_ref().map(|drift| evaluate(&file, drift, measure, washout)).transpose()?,
        });
    }
    if args.json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    let Some(first) = rows.first() else { return Ok(()) };
    println!("| model | weights | training [s] | δISS residual | scenario | {} |", header(&first.before));
    println!("| --- | ---: | ---: | ---: | --- | {} |", rule(&first.before));
    for r in &rows {
        let residual = r.stability_residual.map(|v| format!("{v:+.3}")).unwrap_or_else(|| "-".into());
        let after = r.after.as_ref().map(|e| ("after drift", e));
        for (scenario, e) in std::iter::once(("before drift", &r.before)).chain(after) {
            println!(
                "| {} | {} | {:.1} | {residual} | {scenario} | {} |",
                r.model,
                r.n_params,
                r.training_s,
                cells(e)
            );
        }
    }
    println!(
        "MSE of normalised outputs [1e-5], after a washout of {washout} samples ({} s), mean over sequences.",
        washout as f64 * dataset.manifest.signals.tau
    );
    Ok(())
}
