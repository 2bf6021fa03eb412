//! `lifelong simulate`: runs the plant on given or generated inputs and writes its outputs.

use crate::files::{read_text, write_atomic};
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::data::{add_measurement_noise, parse_sequence, write_sequence, Sequence};
use lifelong::plant::{simulate, DriftSchedule, DEFAULT_INITIAL_STATE, N_OUTPUTS};
use lifelong::rng::Rng;
use lifelong::scenario::Scenario;
use std::path::{Path, PathBuf};

/// Simulate reactor 2 and write a sequence file with its outputs.
///
/// Inputs come from --inputs (a sequence file; if it has output columns, row 0's outputs are
/// the initial state, otherwise the state starts at H2=35, xA2=0.55, xB2=0.38, T2=400), or are
/// drawn by the excitation protocol of --scenario when --inputs is absent.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Input sequence file (columns t,H1,xA1,xB1,T1,F20,Q2[,H2,xA2,xB2,T2], t = 0, 0.1, ...).
    #[arg(long, value_name = "IN.csv")]
    inputs: Option<PathBuf>,
    /// Where to write the simulated sequence (same format, with outputs).
    #[arg(long, value_name = "OUT.csv")]
    out: PathBuf,
    /// Parameter drift: `paper` (kA 0.336 -> 0.326 over t in [100, 200] s) or a drift TOML file
    /// (schemas/drift.schema.json). Replaces the scenario's drift.
    #[arg(long, value_name = "paper|FILE.toml")]
    drift: Option<String>,
    /// Measurement noise standard deviation in physical units: one value for every output, or
    /// four comma-separated values for H2,xA2,xB2,T2. Replaces the scenario's noise.
    #[arg(long, value_name = "SIGMA[,SIGMA,SIGMA,SIGMA]", value_parser = parse_noise)]
    noise: Option<[f64; N_OUTPUTS]>,
    /// Seed of the noise (and of the generated inputs with --scenario). Replaces the scenario's.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// A scenario TOML file (schemas/scenario.schema.json): parameters, initial state, drift,
    /// noise, seed, and the excitation and duration used when --inputs is absent.
    #[arg(long, value_name = "FILE.toml")]
    scenario: Option<PathBuf>,
}

fn parse_noise(text: &str) -> Result<[f64; N_OUTPUTS], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>().map_err(|_| format!("'{s}' is not a number")))
        .collect::<Result<_, _>>()?;
    if values.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err("noise levels must be finite and >= 0".into());
    }
    match values.len() {
        1 => Ok([values[0]; N_OUTPUTS]),
        N_OUTPUTS => Ok(std::array::from_fn(|i| values[i])),
        n => Err(format!("expected 1 or 4 values, got {n}")),
    }
}

/// Reads a TOML file into `T`, naming the file in the error (the TOML error gives line and column).
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = read_text(path)?;
    toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Reads and checks a scenario file (schemas/scenario.schema.json), naming it in the error.
pub fn read_scenario(path: &Path) -> Result<Scenario> {
    read_toml::<Scenario>(path)?.validate().with_context(|| format!("{}: invalid scenario", path.display()))
}

/// `paper` or a drift file.
pub fn load_drift(spec: &str) -> Result<DriftSchedule> {
    let schedule =
        if spec == "paper" { DriftSchedule::paper() } else { read_toml::<DriftSchedule>(Path::new(spec))? };
    schedule.validate().with_context(|| format!("{spec}: invalid drift schedule"))
}

/// Reads and checks a sequence file, naming it in the error with line and column.
pub fn read_sequence(path: &Path) -> Result<Sequence> {
    let text = read_text(path)?;
    parse_sequence(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

pub fn run(args: SimulateArgs) -> Result<()> {
    let scenario = match &args.scenario {
        Some(path) => read_scenario(path)?,
        None => Scenario { drift: vec![], ..Scenario::paper() },
    };
    let mut plant = scenario.plant();
    if let Some(spec) = &args.drift {
        plant.drift = load_drift(spec)?;
    }
    let seed = args.seed.unwrap_or(scenario.seed);
    let (inputs, initial_state) = match &args.inputs {
        Some(path) => {
            let given = read_sequence(path)?;
            let x0 = given.outputs.first().copied().unwrap_or(DEFAULT_INITIAL_STATE);
            (given.inputs, x0)
        }
        None if args.scenario.is_some() => {
            let mut rng = Rng::for_stream(seed, &[0]);
            (scenario.excitation.generate(&mut rng, scenario.samples()), scenario.initial_state)
        }
        None => bail!("give --inputs IN.csv, or --scenario FILE.toml to generate inputs"),
    };
    let mut outputs = simulate(&plant, &initial_state, &inputs);
    let noise = args.noise.unwrap_or(scenario.noise.as_array());
    if noise.iter().any(|&s| s > 0.0) {
        add_measurement_noise(&mut outputs, &noise, &mut Rng::for_stream(seed, &[1]));
    }
    let n = inputs.len();
    let text = write_sequence(&Sequence { inputs, outputs });
    write_atomic(&args.out, text.as_bytes())?;
    eprintln!("wrote {} ({n} samples, {:.1} s)", args.out.display(), n as f64 / 10.0);
    Ok(())
}
