//! `lifelong eval`: the table error measure of a model on one split of a dataset.

use crate::dataset::LoadedDataset;
use crate::files::read_text;
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use lifelong::data::{OutputErrors, Split};
use lifelong::evaluation::evaluate;
use lifelong::model_file::ModelFile;
use lifelong::models::RecurrentModel;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Evaluate a model's open-loop prediction on a split of a dataset: MSE of the normalised
/// outputs, per output and averaged, after the dataset's washout (reactor 2: 10 s), averaged over the sequences.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Model file (from `lifelong train`).
    #[arg(long, value_name = "FILE")]
    model: PathBuf,
    /// Dataset directory (from `lifelong dataset`).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Which split.
    #[arg(long, value_enum, default_value = "test")]
    split: SplitArg,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// The splits, as clap values.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SplitArg {
    /// Nominal plant, training sequences.
    Train,
    /// Nominal plant, held-out sequences ("before drift").
    Test,
    /// Drifted plant ("after drift").
    Drift,
    /// Early-stopping sequences of an imported dataset.
    Validation,
}

impl From<SplitArg> for Split {
    fn from(s: SplitArg) -> Self {
        match s {
            SplitArg::Train => Split::Train,
            SplitArg::Test => Split::Test,
            SplitArg::Drift => Split::Drift,
            SplitArg::Validation => Split::Validation,
        }
    }
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
struct Report {
    model: String,
    n_params: usize,
    split: String,
    mse: OutputErrors,
    #[serde(skip_serializing_if = "Option::is_none")]
    stability_residual: Option<f64>,
}

/// Reads and checks a model file, naming it in the error.
pub fn read_model(path: &Path) -> Result<ModelFile> {
    let text = read_text(path)?;
    ModelFile::from_json(&text).with_context(|| format!("{}: refused", path.display()))
}

pub fn run(args: EvalArgs) -> Result<()> {
    let file = read_model(&args.model)?;
    let dataset = LoadedDataset::open(&args.data)?;
    let split = Split::from(args.split);
    let sequences = dataset.sequences(split)?;
    let measure = &dataset.manifest.normalisation;
    if measure != &file.normalisation {
        eprintln!(
            "note: the model was normalised on another training set; errors use this dataset's normalisation"
        );
    }
    let mse = evaluate(&file, &sequences, measure, dataset.manifest.washout_samples)?;
    let mse_report = mse.clone();
    let report = Report {
        model: file.model.family().to_string(),
        n_params: file.model.n_params(),
        split: split.name().to_string(),
        mse: mse_report,
        stability_residual: file.model.stability_residual(),
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{} ({} weights) on {} ({} sequences)",
            report.model,
            report.n_params,
            report.split,
            sequences.len()
        );
        let names: String =
            mse.names().iter().chain(["avg".to_string()].iter()).map(|n| format!("{n:<8}")).collect();
        println!("  MSE [1e-5]   {}", names.trim_end());
        let values: String =
            mse.per_output().iter().chain([mse.avg].iter()).map(|e| format!("{:<7.3} ", e * 1e5)).collect();
        println!("              {}", values.trim_end());
        if let Some(r) = report.stability_residual {
            println!(
                "  δISS residual {r:+.4} ({})",
                if r < 0.0 { "condition holds" } else { "condition not met" }
            );
        }
    }
    Ok(())
}
