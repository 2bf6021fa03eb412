//! `lifelong adapt-offline`: the adapter run on a recording's io samples, reproducing the
//! recorded weight versions bit for bit.

use crate::files::{read_text, write_atomic};
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::messages::encode;
use lifelong::model_file::ModelFile;
use lifelong::recording::Recording;
use lifelong::service::{adapt_recording, AdapterServiceConfig};
use lifelong::topics::PlantId;
use std::path::PathBuf;

/// Run the adapter logic on the io samples of a recording and check that it reproduces the
/// recorded weight versions bit for bit (all fields but the wall-clock solve time). The
/// recording must start where the recorded adapter started (not from a resumed checkpoint).
#[derive(Debug, Args)]
pub struct AdaptOfflineArgs {
    /// The MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    recording: PathBuf,
    /// Model file the recorded adapter started from (default: the config's, models/lstm.json).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// The recorded adapter's settings file (lifelong-adapter --config).
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// The recorded adapter's --preset (`default` or `paper`), if it had one; the shipped
    /// reference recording was made with `paper`.
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    preset: Option<lifelong::adaptation::Preset>,
    /// Plant id (default: the config's, reactor2).
    #[arg(long, value_name = "ID")]
    plant: Option<String>,
    /// The recorded adapter's --adapt-between FROM:UNTIL (seconds), if it had one (the demo's
    /// is 100:200).
    #[arg(long, value_name = "FROM:UNTIL", value_parser = lifelong::service::parse_seconds_interval)]
    adapt_between: Option<[f64; 2]>,
    /// Write every update produced here, one JSON message per line.
    #[arg(long, value_name = "FILE.jsonl")]
    out: Option<PathBuf>,
}

pub fn run(args: AdaptOfflineArgs) -> Result<()> {
    let mut config = match &args.config {
        Some(path) => AdapterServiceConfig::from_toml(&read_text(path)?)
            .with_context(|| format!("{}", path.display()))?,
        None => AdapterServiceConfig::default(),
    };
    if let Some(preset) = args.preset {
        config.adapter = preset.config();
    }
    config.model = args.model.clone().unwrap_or(config.model);
    config.plant = args.plant.clone().unwrap_or(config.plant);
    config.adapter.adapt_between_s = args.adapt_between.or(config.adapter.adapt_between_s);
    let config = config.validate()?;
    let plant = PlantId::new(&config.plant)?;
    let file = ModelFile::from_json(&read_text(&config.model)?)
        .with_context(|| format!("{}", config.model.display()))?;
    let bytes = std::fs::read(&args.recording)
        .with_context(|| format!("cannot read {}", args.recording.display()))?;
    let recording = Recording::from_bytes(&bytes).with_context(|| format!("{}", args.recording.display()))?;
    let report = adapt_recording(&recording, &file, config.adapter, &plant)?;
    if let Some(out) = &args.out {
        let mut text = Vec::new();
        for w in &report.produced {
            text.extend(encode(w)?);
            text.push(b'\n');
        }
        write_atomic(out, &text)?;
        eprintln!("wrote {}", out.display());
    }
    println!(
        "{} io samples ({} refused), {} updates produced; {} of {} recorded versions reproduced bit for bit",
        report.io_messages,
        report.rejected.total(),
        report.produced.len(),
        report.matched,
        report.recorded
    );
    for (version, why) in report.mismatches.iter().take(5) {
        println!("version {version} differs: {why}");
    }
    if !report.missing.is_empty() {
        println!("{} recorded versions not produced (first: {})", report.missing.len(), report.missing[0]);
    }
    if report.recorded == 0 {
        bail!("the recording has no weights on lifelong/{plant}/weights to compare with");
    }
    if !report.reproduced() {
        bail!("the recorded weights were not reproduced (same model, settings and a recording from the adapter's start?)");
    }
    Ok(())
}
