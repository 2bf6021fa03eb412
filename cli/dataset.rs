//! `lifelong dataset`: generates the paper's data sets into a directory; and reading them back.

use crate::files::{create_dir_atomic, read_text, write_atomic};
use crate::simulate::read_sequence;
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::data::{generate_dataset, write_sequence, DatasetConfig, DatasetManifest, Sequence, Split};
use lifelong::plant::{NamedParameters, System};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Generate a plant's data sets: 100 training and 36 test sequences of the nominal plant and
/// 35 drift-validation sequences of the drifted plant (reactor 2, the paper's: kA = 0.326, 100 s
/// each; quadruple tank: k1 = 2.83, 2000 s each), 1000 samples each, as sequence files under
/// train/, test/ and drift/, with a dataset.json manifest (schemas/dataset.schema.json). The
/// same seed gives the same bytes.
#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// The plant: reactor2 (the default) or quadtank.
    #[arg(long, default_value = "reactor2", value_name = "SYSTEM")]
    system: System,
    /// Directory to create. It appears complete or not at all.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Seed of the excitation.
    #[arg(long, default_value_t = 1, value_name = "S")]
    seed: u64,
    /// Replace DIR if it exists and is not empty.
    #[arg(long)]
    force: bool,
    /// kA of reactor 2's training and test plant (default: Table I's 0.336). With 0.326 the
    /// training set is the drifted plant's: the data of the "retrained from scratch" baseline.
    /// Short for `--set kA=KA`.
    #[arg(long, value_name = "KA")]
    ka: Option<f64>,
    /// A parameter of the training and test plant, by the plant's name (e.g. `k1=2.83` for the
    /// quadruple tank's retrained baseline). Repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    set: Vec<(String, f64)>,
}

fn parse_assignment(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text.split_once('=').ok_or_else(|| format!("'{text}' is not NAME=VALUE"))?;
    let value: f64 = value.trim().parse().map_err(|_| format!("'{value}' is not a number"))?;
    if !value.is_finite() {
        return Err(format!("{name}: the value must be finite"));
    }
    Ok((name.trim().to_string(), value))
}

pub fn run(args: DatasetArgs) -> Result<()> {
    let start = Instant::now();
    let mut config = DatasetConfig::benchmark(args.system, args.seed);
    let mut set = args.set.clone();
    if let Some(ka) = args.ka {
        if args.system != System::Reactor2 {
            bail!("--ka is reactor 2's; for the {} use --set NAME=VALUE", args.system);
        }
        if !(ka.is_finite() && ka > 0.0) {
            bail!("--ka must be a positive number, got {ka}");
        }
        set.push(("kA".into(), ka));
    }
    args.system.check_names(set.iter().map(|(n, _)| n.as_str())).context("--set")?;
    for (name, value) in &set {
        config.nominal.set_named(name, *value);
    }
    let dataset = generate_dataset(&config);
    let generated = start.elapsed();
    create_dir_atomic(&args.out, args.force, |dir| {
        for split in Split::SIMULATED {
            std::fs::create_dir(dir.join(split.name()))?;
            let files = &dataset.manifest.split(split).context("manifest lacks a split")?.files;
            for (file, sequence) in files.iter().zip(&dataset.sequences[split as usize]) {
                write_atomic(
                    &dir.join(file),
                    write_sequence(sequence, &dataset.manifest.signals).as_bytes(),
                )?;
            }
        }
        let mut manifest = serde_json::to_string_pretty(&dataset.manifest)?;
        manifest.push('\n');
        write_atomic(&dir.join("dataset.json"), manifest.as_bytes())
    })?;
    let counts = dataset.sequences.each_ref().map(Vec::len);
    eprintln!(
        "wrote {}: {} train, {} test, {} drift sequences of {} (seed {}) in {:.2} s ({:.2} s simulating)",
        args.out.display(),
        counts[0],
        counts[1],
        counts[2],
        args.system,
        args.seed,
        start.elapsed().as_secs_f64(),
        generated.as_secs_f64()
    );
    Ok(())
}

/// A dataset read back from its directory.
pub struct LoadedDataset {
    /// Its manifest.
    pub manifest: DatasetManifest,
    /// Where it is.
    pub dir: PathBuf,
}

impl LoadedDataset {
    /// Reads and checks `DIR/dataset.json`.
    pub fn open(dir: &Path) -> Result<Self> {
        let path = dir.join("dataset.json");
        let text = read_text(&path)?;
        let manifest = DatasetManifest::from_json(&text).with_context(|| format!("{}", path.display()))?;
        Ok(Self { manifest, dir: dir.to_path_buf() })
    }

    /// True when the dataset has this split.
    pub fn has(&self, split: Split) -> bool {
        self.manifest.split(split).is_some()
    }

    /// Reads every sequence of a split, checking that each has outputs and the manifest's
    /// length: exactly, for a simulated plant; for imported data, which keeps the remainder of
    /// a log segment, at most, and longer than the washout.
    pub fn sequences(&self, split: Split) -> Result<Vec<Sequence>> {
        let entry = self
            .manifest
            .split(split)
            .with_context(|| format!("{}: no {} split", self.dir.display(), split.name()))?;
        entry
            .files
            .iter()
            .map(|file| {
                let path = self.dir.join(file);
                let sequence = read_sequence(&path, &self.manifest.signals)?;
                let (n, m) = (sequence.len(), &self.manifest);
                let length_ok = if m.system.is_some() {
                    n == m.samples_per_sequence
                } else {
                    n > m.washout_samples && n <= m.samples_per_sequence
                };
                if !sequence.has_outputs() || !length_ok {
                    bail!("{}: expected {} samples with outputs", path.display(), m.samples_per_sequence);
                }
                Ok(sequence)
            })
            .collect()
    }
}
