//! `lifelong figures`: the paper's Figures 3 and 4, open-loop prediction of xA2 and xB2 by a
//! model against the ground truth on one sequence, as PNG files.

use crate::dataset::LoadedDataset;
use crate::eval::{read_model, SplitArg};
use crate::plot::{line_chart, output_points, Curve, MODEL, TRUTH};
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::data::Split;
use lifelong::evaluation::predict;
use std::path::PathBuf;

/// Plot a model's open-loop prediction of every output against the ground truth on one
/// sequence (after the dataset's washout): `<out>/<family>_<split>_<index>_<output>.png`. With the
/// test split and xA2 / xB2 these are the paper's Figures 3 and 4.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// Model file.
    #[arg(long, value_name = "FILE")]
    model: PathBuf,
    /// Dataset directory.
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Which split.
    #[arg(long, value_enum, default_value = "test")]
    split: SplitArg,
    /// Which sequence of the split.
    #[arg(long, default_value_t = 0)]
    index: usize,
    /// Directory for the PNG files (created if needed).
    #[arg(long, default_value = "figures", value_name = "DIR")]
    out: PathBuf,
}

pub fn run(args: FiguresArgs) -> Result<()> {
    let file = read_model(&args.model)?;
    let dataset = LoadedDataset::open(&args.data)?;
    let split = Split::from(args.split);
    let sequences = dataset.sequences(split)?;
    let Some(sequence) = sequences.get(args.index) else {
        bail!(
            "{} has {} {} sequences, no index {}",
            args.data.display(),
            sequences.len(),
            split.name(),
            args.index
        );
    };
    let predicted = predict(&file, sequence)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let washout = dataset.manifest.washout_samples;
    let family = lifelong::models::RecurrentModel::family(&file.model);
    for (i, name) in file.signals.output_names().into_iter().enumerate() {
        let points = |ys: &[Vec<f64>]| output_points(ys, &file.signals, i, washout);
        let path = args.out.join(format!("{family}_{}_{:03}_{name}.png", split.name(), args.index));
        let curves = [
            Curve {
                label: "ground truth".into(),
                color: TRUTH,
                dashed: false,
                points: points(&sequence.outputs),
            },
            Curve {
                label: format!("{family} open loop"),
                color: MODEL,
                dashed: true,
                points: points(&predicted),
            },
        ];
        let title = format!("{name}: open-loop prediction, {} sequence {}", split.name(), args.index);
        line_chart(&path, &title, "t [s]", name, &curves)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
