//! `lifelong export`: a model file in an interchange format (ONNX) for other runtimes.

use crate::eval::read_model;
use crate::files::write_atomic;
use anyhow::{Context, Result};
use clap::Args;
use lifelong::export::{check_vector, export, ExportFormat};
use lifelong::models::RecurrentModel;
use std::path::PathBuf;

/// Seed of the check vector's inputs: fixed, so that the same model gives the same vector.
const CHECK_SEED: u64 = 33;

// The command's help is its doc comment in `main.rs`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Model file (from `lifelong train`).
    #[arg(long, value_name = "FILE")]
    model: PathBuf,
    /// Interchange format: onnx.
    #[arg(long, value_name = "FORMAT", value_parser = parse_format)]
    format: ExportFormat,
    /// Where to write the exported model; written whole or not at all.
    #[arg(long, value_name = "MODEL.onnx")]
    out: PathBuf,
    /// u and y in the model's normalised units ([-1, 1] over each signal's range) instead of
    /// physical ones.
    #[arg(long)]
    normalised: bool,
    /// Also write lifelong's own simulation of the model on test inputs (JSON: two sequences
    /// of inputs, outputs and states, in the graph's units), to check a runtime against.
    #[arg(long, value_name = "FILE.json")]
    check_vector: Option<PathBuf>,
}

fn parse_format(name: &str) -> Result<ExportFormat, String> {
    name.parse().map_err(|e: lifelong::export::ExportError| e.to_string())
}

pub fn run(args: ExportArgs) -> Result<()> {
    let file = read_model(&args.model)?;
    let what = || format!("{}: cannot be written as {}", args.model.display(), args.format.name());
    let bytes = export(&file, args.format, args.normalised, 0).with_context(what)?;
    let check = match &args.check_vector {
        Some(path) => {
            let vector = check_vector::check_vector(&file, args.normalised, CHECK_SEED).with_context(what)?;
            Some((path, serde_json::to_vec(&vector)?))
        }
        None => None,
    };
    write_atomic(&args.out, &bytes).with_context(|| {
        format!("cannot write the {} model to {}", args.format.name(), args.out.display())
    })?;
    if let Some((path, text)) = check {
        write_atomic(path, &text)
            .with_context(|| format!("cannot write the check vector to {}", path.display()))?;
    }
    println!("{}: {} model, {} bytes", args.out.display(), file.model.family(), bytes.len());
    Ok(())
}
