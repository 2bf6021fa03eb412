//! `lifelong observers`: the state estimators compared on plants whose true state is known.

use crate::eval::read_model;
use anyhow::Result;
use clap::Args;
use lifelong::observer::{compare_estimators, ComparisonConfig};
use std::path::PathBuf;

/// Compare the state estimators (open loop, the LSTM gate observer of Terzi et al. 2021 with
/// two gain designs, extended and steady-state Kalman filters) on plants that are networks
/// themselves, so the true state is known: RMS state and output errors over time, with the
/// estimator's model matched to the plant and with its weights perturbed by 5 %.
#[derive(Debug, Args)]
pub struct ObserversArgs {
    /// Models whose networks play the plants.
    #[arg(long = "model", num_args = 1.., default_values = ["models/lstm.json", "models/gru.json"])]
    models: Vec<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(args: ObserversArgs) -> Result<()> {
    let plants = args.models.iter().map(|p| read_model(p).map(|f| f.model)).collect::<Result<Vec<_>>>()?;
    let report = compare_estimators(&plants, &ComparisonConfig::default())?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.table());
        println!("cells: RMS state error / RMS output error (normalised units) over the sample range");
    }
    Ok(())
}
