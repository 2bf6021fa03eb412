//! `lifelong dataset`: generates the paper's data sets into a directory.

use crate::files::{create_dir_atomic, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use lifelong::data::{generate_dataset, write_sequence, DatasetConfig, Split};
use std::path::PathBuf;
use std::time::Instant;

/// Generate the paper's data sets: 100 training and 36 test sequences of the nominal plant and
/// 35 drift-validation sequences of the drifted plant (kA = 0.326), 100 s = 1000 samples each,
/// as sequence files under train/, test/ and drift/, with a dataset.json manifest
/// (schemas/dataset.schema.json). The same seed gives the same bytes.
#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// Directory to create. It appears complete or not at all.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Seed of the excitation.
    #[arg(long, default_value_t = 1, value_name = "S")]
    seed: u64,
    /// Replace DIR if it exists and is not empty.
    #[arg(long)]
    force: bool,
}

pub fn run(args: DatasetArgs) -> Result<()> {
    let start = Instant::now();
    let dataset = generate_dataset(&DatasetConfig::paper(args.seed));
    let generated = start.elapsed();
    create_dir_atomic(&args.out, args.force, |dir| {
        for split in Split::ALL {
            std::fs::create_dir(dir.join(split.name()))?;
            let files = &dataset.manifest.split(split).context("manifest lacks a split")?.files;
            for (file, sequence) in files.iter().zip(&dataset.sequences[split as usize]) {
                write_atomic(&dir.join(file), write_sequence(sequence).as_bytes())?;
            }
        }
        let mut manifest = serde_json::to_string_pretty(&dataset.manifest)?;
        manifest.push('\n');
        write_atomic(&dir.join("dataset.json"), manifest.as_bytes())
    })?;
    let counts = dataset.sequences.each_ref().map(Vec::len);
    eprintln!(
        "wrote {}: {} train, {} test, {} drift sequences (seed {}) in {:.2} s ({:.2} s simulating)",
        args.out.display(),
        counts[0],
        counts[1],
        counts[2],
        args.seed,
        start.elapsed().as_secs_f64(),
        generated.as_secs_f64()
    );
    Ok(())
}
