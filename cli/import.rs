//! `lifelong import`: a dataset from a real plant's logs (CSV files or a recording), in the
//! layout and manifest `lifelong dataset` writes.

use crate::files::{create_dir_atomic, read_text, write_atomic};
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::data::{build_dataset, parse_csv_log, parse_recording, write_sequence, ImportConfig, Segments};
use lifelong::recording::Recording;
use lifelong::signals::Signals;
use lifelong::topics::PlantId;
use std::path::PathBuf;
use std::time::Instant;

/// Build a dataset from logs of a plant: CSV files (columns matched by the signal description's
/// names in any order, extra columns ignored, time in `t` or the description's time_column), or
/// the io samples of one plant in an MCAP recording. A time step that is not tau (within
/// 1e-6 s + 1 % of tau), a skipped seq or a restart splits the log into segments; segments are
/// cut into sequences, and a remainder no longer than the washout is dropped. The sequences are
/// shuffled by --seed into train, test and, with --validation-fraction, validation splits
/// (which `lifelong train` then uses for early stopping); the normalisation is fitted to the
/// training split. A bad log is refused with its file, line and column, and nothing is written.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The plant's signal description (TOML, schemas/signals.schema.json).
    #[arg(long, value_name = "FILE.toml")]
    signals: PathBuf,
    /// Directory to create. It appears complete or not at all.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// A CSV log, or a directory whose *.csv files are read in name order. Repeatable.
    #[arg(long, value_name = "FILE_OR_DIR", required_unless_present = "mcap", conflicts_with = "mcap")]
    csv: Vec<PathBuf>,
    /// An MCAP recording whose `lifelong/<plant>/io` samples are imported (needs --plant).
    #[arg(long, value_name = "FILE.mcap", requires = "plant")]
    mcap: Option<PathBuf>,
    /// The plant id of the recording's io samples.
    #[arg(long, value_name = "ID", requires = "mcap")]
    plant: Option<String>,
    /// Samples per sequence.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    sequence_samples: usize,
    /// Samples the error measure discards at the start of each sequence (the manifest's
    /// washout_samples).
    #[arg(long, default_value_t = 100, value_name = "N")]
    washout: usize,
    /// Fraction of the sequences for the test split.
    #[arg(long, default_value_t = 0.2, value_name = "F")]
    test_fraction: f64,
    /// Fraction of the sequences for a validation split (0 = none).
    #[arg(long, default_value_t = 0.0, value_name = "F")]
    validation_fraction: f64,
    /// Seed of the assignment of sequences to splits.
    #[arg(long, default_value_t = 1, value_name = "S")]
    seed: u64,
    /// Replace DIR if it exists and is not empty.
    #[arg(long)]
    force: bool,
}

/// The CSV files behind the --csv arguments: files as given, directories' *.csv by name.
fn csv_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .with_context(|| format!("cannot read {}", path.display()))?
                .map(|e| e.map(|e| e.path()))
                .collect::<std::io::Result<_>>()
                .with_context(|| format!("cannot read {}", path.display()))?;
            found.retain(|p| p.is_file() && p.extension().is_some_and(|e| e == "csv"));
            if found.is_empty() {
                bail!("{} holds no .csv file", path.display());
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(path.clone());
        }
    }
    Ok(files)
}

fn read_logs(args: &ImportArgs, signals: &Signals) -> Result<Segments> {
    let mut all = Segments::default();
    if let (Some(path), Some(plant)) = (&args.mcap, &args.plant) {
        let plant = PlantId::new(plant).context("--plant")?;
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let recording = Recording::from_bytes(&bytes).with_context(|| format!("{}", path.display()))?;
        return Ok(parse_recording(&path.display().to_string(), &recording, &plant, signals)?);
    }
    for file in csv_files(&args.csv)? {
        let text = read_text(&file)?;
        let log = parse_csv_log(&file.display().to_string(), &text, signals)?;
        all.rows += log.rows;
        all.segments.extend(log.segments);
    }
    Ok(all)
}

pub fn run(args: ImportArgs) -> Result<()> {
    let start = Instant::now();
    let signals = Signals::from_toml(&read_text(&args.signals)?)
        .with_context(|| format!("{}: refused", args.signals.display()))?;
    let logs = read_logs(&args, &signals)?;
    let config = ImportConfig {
        samples: args.sequence_samples,
        washout: args.washout,
        test_fraction: args.test_fraction,
        validation_fraction: args.validation_fraction,
        seed: args.seed,
    };
    let dataset = build_dataset(&signals, &logs.segments, &config)?;
    let read = start.elapsed().as_secs_f64();
    create_dir_atomic(&args.out, args.force, |dir| {
        for (split, sequences) in &dataset.splits {
            std::fs::create_dir(dir.join(split.name()))?;
            let files = &dataset.manifest.split(*split).context("manifest lacks a split")?.files;
            for (file, sequence) in files.iter().zip(sequences) {
                write_atomic(&dir.join(file), write_sequence(sequence, &signals).as_bytes())?;
            }
        }
        let mut manifest = serde_json::to_string_pretty(&dataset.manifest)?;
        manifest.push('\n');
        write_atomic(&dir.join("dataset.json"), manifest.as_bytes())
    })?;
    let counts: Vec<String> =
        dataset.splits.iter().map(|(split, s)| format!("{} {}", s.len(), split.name())).collect();
    eprintln!(
        "wrote {}: {} rows read in {} segments, {} sequences of up to {} samples ({}), {} samples dropped \
         (remainders of at most {} samples); {:.0} rows/s read, {:.2} s in all",
        args.out.display(),
        logs.rows,
        logs.segments.len(),
        dataset.splits.iter().map(|(_, s)| s.len()).sum::<usize>(),
        args.sequence_samples,
        counts.join(", "),
        dataset.dropped_samples,
        args.washout,
        logs.rows as f64 / read.max(1e-9),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_directory_means_its_csv_files_in_name_order() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["b.csv", "a.csv", "notes.txt"] {
            std::fs::write(dir.path().join(name), "").unwrap();
        }
        let files = super::csv_files(&[dir.path().to_path_buf()]).unwrap();
        let names: Vec<_> = files.iter().map(|f| f.file_name().unwrap().to_str().unwrap()).collect();
        assert_eq!(names, ["a.csv", "b.csv"]);
    }
}
