//! `lifelong simulate`: runs a simulated plant on given or generated inputs and writes its
//! outputs.

use crate::files::{read_text, write_atomic};
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::data::{add_measurement_noise, parse_sequence, write_sequence, Sequence};
use lifelong::plant::{DriftSchedule, System};
use lifelong::rng::Rng;
use lifelong::scenario::Scenario;
use lifelong::signals::Signals;
use std::path::{Path, PathBuf};

/// Simulate a plant (reactor 2 or the quadruple tank) and write a sequence file with its
/// outputs.
///
/// Inputs come from --inputs (a sequence file; for reactor 2, whose outputs are its states, row
/// 0's outputs, if the file has them, are the initial state), or are drawn by the excitation
/// protocol of --scenario when --inputs is absent. Otherwise the plant starts where its
/// scenario says, by default at H2=35, xA2=0.55, xB2=0.38, T2=400 (reactor 2) or
/// h = (12.4, 12.7, 1.8, 1.4) cm (quadruple tank).
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The plant, when no --scenario names one: reactor2 (the default) or quadtank.
    #[arg(long, value_name = "SYSTEM")]
    system: Option<System>,
    /// Input sequence file: columns t, the inputs, optionally the outputs (reactor 2:
    /// t,H1,xA1,xB1,T1,F20,Q2[,H2,xA2,xB2,T2], t = 0, 0.1, ...; quadruple tank: t,v1,v2[,h1,h2],
    /// t = 0, 2, ...).
    #[arg(long, value_name = "IN.csv")]
    inputs: Option<PathBuf>,
    /// Where to write the simulated sequence (same format, with outputs).
    #[arg(long, value_name = "OUT.csv")]
    out: PathBuf,
    /// Parameter drift: `benchmark` (the plant's: kA 0.336 -> 0.326 over [100, 200] s for
    /// reactor 2, also called `paper`; k1 3.33 -> 2.83 over [1000, 2000] s for the quadruple
    /// tank) or a drift TOML file (schemas/drift.schema.json), or a scenario file of the same
    /// plant, whose [[drift]] is taken. Replaces the scenario's drift.
    #[arg(long, value_name = "benchmark|FILE.toml")]
    drift: Option<String>,
    /// Measurement noise standard deviation in physical units: one value for every output, or
    /// one per output, comma-separated, in output order. Replaces the scenario's noise.
    #[arg(long, value_name = "SIGMA[,SIGMA...]", value_parser = parse_noise)]
    noise: Option<NoiseArg>,
    /// Seed of the noise (and of the generated inputs with --scenario). Replaces the scenario's.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// A scenario TOML file (schemas/scenario.schema.json): plant, parameters, initial state,
    /// drift, noise, seed, and the excitation and duration used when --inputs is absent.
    #[arg(long, value_name = "FILE.toml")]
    scenario: Option<PathBuf>,
}

/// `--noise`: one level, or one per output (their number is checked once the plant is known).
#[derive(Debug, Clone)]
pub struct NoiseArg(Vec<f64>);

fn parse_noise(text: &str) -> Result<NoiseArg, String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>().map_err(|_| format!("'{s}' is not a number")))
        .collect::<Result<_, _>>()?;
    if values.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err("noise levels must be finite and >= 0".into());
    }
    Ok(NoiseArg(values))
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

/// `benchmark` (or `paper`, reactor 2's name for it) or a drift file, checked against the
/// plant's parameters. A scenario file is a drift file too: its `[[drift]]` tables are taken,
/// once its plant is the one simulated.
pub fn load_drift(spec: &str, system: System) -> Result<DriftSchedule> {
    let schedule = match spec {
        "benchmark" => system.benchmark_drift(),
        "paper" if system == System::Reactor2 => DriftSchedule::paper(),
        "paper" => bail!("`paper` is reactor 2's drift; the {system}'s is `benchmark`"),
        _ => {
            let text = read_text(Path::new(spec))?;
            let schedule = match toml::from_str::<DriftSchedule>(&text) {
                Ok(schedule) => schedule,
                Err(_) if is_scenario(&text) => scenario_drift(spec, &text, system)
                    .with_context(|| format!("{spec} is a scenario file, whose drift --drift takes"))?,
                Err(e) => bail!("{spec}: {e}"),
            };
            if let Err(e) = system.check_drift(&schedule) {
                bail!("{spec}: {}{e}", locate(&text, &format!("\"{}\"", e.name)));
            }
            schedule
        }
    };
    schedule.validate().with_context(|| format!("{spec}: invalid drift schedule"))
}

/// Whether `text` is a TOML table with a key of a scenario that a drift file has not.
fn is_scenario(text: &str) -> bool {
    const SCENARIO_ONLY: [&str; 10] = [
        "name",
        "system",
        "duration_s",
        "seed",
        "parameters",
        "initial_state",
        "noise",
        "excitation",
        "adapt_between_s",
        "drift_end_s",
    ];
    toml::from_str::<toml::Table>(text).is_ok_and(|t| t.keys().any(|k| SCENARIO_ONLY.contains(&k.as_str())))
}

/// The drift of a scenario file, refused if the scenario is of another plant.
fn scenario_drift(spec: &str, text: &str, system: System) -> Result<DriftSchedule> {
    let scenario: Scenario = toml::from_str(text).map_err(|e| anyhow::anyhow!("{e}"))?;
    let scenario = scenario.validate()?;
    if scenario.system != system {
        bail!(
            "the scenario's plant is the {} and the plant simulated the {system} (--system): \
             to run the scenario itself, give --scenario {spec}",
            scenario.system
        );
    }
    Ok(DriftSchedule { drift: scenario.drift })
}

/// "line L, column C: " of the first occurrence of `needle` in `text`, or nothing.
fn locate(text: &str, needle: &str) -> String {
    text.lines()
        .enumerate()
        .find_map(|(i, line)| line.find(needle).map(|c| format!("line {}, column {}: ", i + 1, c + 1)))
        .unwrap_or_default()
}

/// Reads and checks a sequence file, naming it in the error with line and column.
pub fn read_sequence(path: &Path, signals: &Signals) -> Result<Sequence> {
    let text = read_text(path)?;
    parse_sequence(&text, signals).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

pub fn run(args: SimulateArgs) -> Result<()> {
    let mut scenario = match &args.scenario {
        Some(path) => read_scenario(path)?,
        None => Scenario { drift: vec![], ..Scenario::benchmark(args.system.unwrap_or_default()) },
    };
    let system = scenario.system;
    if let Some(asked) = args.system.filter(|&s| s != system) {
        bail!("--system {asked}, but the scenario runs {system}");
    }
    if let Some(spec) = &args.drift {
        scenario.drift = load_drift(spec, system)?.drift;
    }
    let plant = scenario.plant();
    let signals = system.signals();
    let seed = args.seed.unwrap_or(scenario.seed);
    let (inputs, initial_state) = match &args.inputs {
        Some(path) => {
            let given = read_sequence(path, &signals)?;
            let from_file = given.outputs.first().filter(|_| system.n_states() == signals.n_outputs());
            let x0 = from_file.cloned().unwrap_or_else(|| scenario.initial_state());
            (given.inputs, x0)
        }
        None if args.scenario.is_some() => {
            let mut rng = Rng::for_stream(seed, &[0]);
            (scenario.excitation().generate(&mut rng, scenario.samples()), scenario.initial_state())
        }
        None => bail!("give --inputs IN.csv, or --scenario FILE.toml to generate inputs"),
    };
    let mut outputs = plant.simulate(&initial_state, &inputs);
    let noise = match args.noise.as_ref().map(|n| &n.0) {
        Some(levels) if levels.len() == 1 => vec![levels[0]; signals.n_outputs()],
        Some(levels) if levels.len() == signals.n_outputs() => levels.clone(),
        Some(levels) => bail!(
            "--noise: expected 1 or {} values ({}), got {}",
            signals.n_outputs(),
            signals.output_names().join(","),
            levels.len()
        ),
        None => scenario.noise_sigma(),
    };
    if noise.iter().any(|&s| s > 0.0) {
        add_measurement_noise(&mut outputs, &noise, &mut Rng::for_stream(seed, &[1]));
    }
    let n = inputs.len();
    let text = write_sequence(&Sequence { inputs, outputs }, &signals);
    write_atomic(&args.out, text.as_bytes())?;
    eprintln!("wrote {} ({n} samples, {:.1} s of {system})", args.out.display(), n as f64 * signals.tau);
    Ok(())
}
