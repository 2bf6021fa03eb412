//! `lifelong-fuzz`: runs the decoders through seeded inputs and writes the counts as JSON; or
//! replays one kept input through its decoder, panic and all.

use anyhow::{bail, Context, Result};
use clap::Parser;
use lifelong_fuzz::{build, fuzz, Options, Verdict, DEFAULT_SEED, NAMES};
use std::path::PathBuf;
use std::process::ExitCode;

/// Fuzz every decoder that takes outside bytes: io sample, weights, command, model in force,
/// settings, signals, scenario, CSV log, MCAP recording, checkpoint.
#[derive(Debug, Parser)]
#[command(name = "lifelong-fuzz", version)]
struct Args {
    /// Decoder to fuzz (repeat for several; default: all).
    #[arg(long = "decoder", value_name = "NAME")]
    decoders: Vec<String>,
    /// Inputs per decoder.
    #[arg(long, value_name = "N", default_value_t = 10_000)]
    inputs: u64,
    /// Seed of the inputs: a run replays exactly from it.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// Where to write the counts as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Folder for the inputs that panicked, broke an invariant or were slow (default: beside
    /// the JSON file, `<name>-findings`).
    #[arg(long, value_name = "DIR")]
    findings: Option<PathBuf>,
    /// Decode this one input through `--decoder` without catching a panic, and say what it did.
    #[arg(long, value_name = "FILE", requires = "decoders")]
    replay: Option<PathBuf>,
}

fn main() -> Result<ExitCode> {
    let args = Args::parse();
    if let Some(path) = &args.replay {
        return replay(&args.decoders, path);
    }
    let findings = args.findings.clone().or_else(|| {
        let json = args.json.as_ref()?;
        let stem = json.file_stem()?.to_string_lossy().into_owned();
        Some(json.with_file_name(format!("{stem}-findings")))
    });
    let options = Options { inputs: args.inputs, seed: args.seed, artifacts: findings, progress: true };
    let report = fuzz(&args.decoders, &options).map_err(anyhow::Error::msg)?;
    print!("{}", report.table());
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(if report.decoders.values().all(|d| d.clean()) { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

fn replay(decoders: &[String], path: &PathBuf) -> Result<ExitCode> {
    let [name] = decoders else { bail!("--replay takes one --decoder") };
    let target =
        build(name).with_context(|| format!("no decoder '{name}' (decoders: {})", NAMES.join(", ")))?;
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let verdict = target.check(&bytes);
    println!("{name}: {verdict:?}");
    Ok(if matches!(verdict, Verdict::Broken(_)) { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}
