//! `lifelong demo --closed-loop`: the loop closed over Zenoh on this machine. Starts the
//! simulator in closed loop (`lifelong-sim --control external`), the adapter, the controller
//! (`lifelong-mpc`) and the recorder as four processes on loopback, runs a closed-loop
//! scenario, and prints the tracking table of the run, read back from the recording: every io
//! sample and every command, with the weights version that produced it. The recording's io
//! samples are then run through the adapter's logic, as `lifelong adapt-offline` does, to show
//! that they reproduce the weights the adapter published.

use crate::bench::procs::{bin_dir, endpoint, free_port, spawn_service};
use crate::demo::{adapter_args, demo_plant};
use crate::eval::read_model;
use crate::files::read_text;
use crate::plants::{check_system, shipped_model};
use anyhow::{anyhow, bail, Context, Result};
use lifelong::adaptation::Preset;
use lifelong::control::SwapCounters;
use lifelong::experiment::closed_loop::{score, ControlScenario, LoopController, LoopTrace, RowPlan};
use lifelong::messages::{decode, ControllerMetrics, IoSample, LoopMetrics, PlantCommand, Weights};
use lifelong::plant::System;
use lifelong::recording::Recording;
use lifelong::service::adapt_recording;
use lifelong::topics::{self, PlantId};
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What the closed-loop demo is asked to run.
pub struct ClosedLoopDemo {
    pub system: Option<System>,
    pub scenario: Option<PathBuf>,
    pub model: Option<PathBuf>,
    pub out: PathBuf,
    pub duration: Option<f64>,
    pub preset: Preset,
    pub speed: f64,
    pub timeout: f64,
}

/// How long a service may take to finish its files and exit on SIGTERM.
const STOP_TIMEOUT: Duration = Duration::from_secs(10);
/// How long the simulator waits for a command before it holds the last one [s].
const COMMAND_TIMEOUT_S: f64 = 1.0;

pub fn run(demo: ClosedLoopDemo) -> Result<()> {
    let started = Instant::now();
    let system = demo.system.unwrap_or_default();
    let scenario_path =
        demo.scenario.clone().unwrap_or_else(|| PathBuf::from(format!("scenarios/control/{system}.toml")));
    let scenario = ControlScenario::from_toml(&read_text(&scenario_path)?)
        .with_context(|| format!("{}: refused", scenario_path.display()))?;
    let system = scenario.plant.system;
    if let Some(asked) = demo.system.filter(|&a| a != system) {
        bail!("--system {asked}, but {} runs {system}", scenario_path.display());
    }
    let model_path = demo.model.clone().unwrap_or_else(|| shipped_model(system, "lstm"));
    let file = read_model(&model_path)?;
    check_system(&file, Some(system))?;
    let duration = demo.duration.unwrap_or(scenario.plant.duration_s);
    let [from, until] = scenario.plant.adaptation_interval();
    let plant = demo_plant(system)?;
    let bin_dir = bin_dir()?;
    let work = std::env::temp_dir().join(format!("lifelong-demo-loop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(work.join("checkpoint"))?;
    if let Some(dir) = demo.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let (sim_port, adapter_port, mpc_port) = (free_port()?, free_port()?, free_port()?);
    let s = |v: &str| v.to_string();
    let scenario_arg = scenario_path.display().to_string();
    let mut sim = spawn_service(
        &bin_dir,
        &work,
        "sim",
        &[
            s("--control"),
            s("external"),
            s("--scenario"),
            scenario_arg.clone(),
            s("--listen"),
            endpoint(sim_port),
            s("--speed"),
            demo.speed.to_string(),
            s("--duration"),
            duration.to_string(),
            s("--command-timeout"),
            COMMAND_TIMEOUT_S.to_string(),
            s("--wait-for"),
            s("adapter,recorder,mpc"),
            s("--plant"),
            plant.to_string(),
        ],
    )?;
    let adapter_args = adapter_args(
        &model_path,
        &plant,
        &work,
        [adapter_port, sim_port],
        format!("{from}:{until}"),
        demo.preset,
    );
    let mut adapter = spawn_service(&bin_dir, &work, "adapter", &adapter_args)?;
    let mut mpc = spawn_service(
        &bin_dir,
        &work,
        "mpc",
        &[
            s("--model"),
            model_path.display().to_string(),
            s("--plant"),
            plant.to_string(),
            s("--scenario"),
            scenario_arg,
            s("--listen"),
            endpoint(mpc_port),
            s("--connect"),
            format!("{},{}", endpoint(sim_port), endpoint(adapter_port)),
            s("--metrics-interval"),
            s("0.5"),
        ],
    )?;
    let mut recorder = spawn_service(
        &bin_dir,
        &work,
        "recorder",
        &[
            s("--plant"),
            plant.to_string(),
            s("--out"),
            demo.out.display().to_string(),
            s("--connect"),
            format!("{},{},{}", endpoint(sim_port), endpoint(adapter_port), endpoint(mpc_port)),
        ],
    )?;
    let samples = (duration / file.signals.tau).round() as u64;
    eprintln!(
        "demo: simulator, adapter, controller and recorder running in closed loop ({samples} samples, speed {})",
        demo.speed
    );
    sim.wait_success(Duration::from_secs_f64(demo.timeout))?;
    let simulated = started.elapsed();
    // The adapter takes the last samples, the controller answers them, the recorder keeps all.
    std::thread::sleep(Duration::from_millis(1500));
    mpc.stop(STOP_TIMEOUT)?;
    adapter.stop(STOP_TIMEOUT)?;
    std::thread::sleep(Duration::from_millis(300));
    recorder.stop(STOP_TIMEOUT)?;
    let _ = std::fs::remove_dir_all(&work);

    let recording = Recording::from_bytes(&std::fs::read(&demo.out)?)?;
    let run = RecordedLoop::read(&recording, &plant)?;
    let mut config = demo.preset.config();
    config.adapt_between_s = Some([from, until]);
    let plan = RowPlan {
        controller: "mpc over zenoh".into(),
        model: format!("adapted ({})", demo.preset.name()),
        run: LoopController::Mpc {
            file: Box::new(file.clone()),
            adapter: Some(Box::new(config.clone())),
            offset_free: scenario.control.offset_free,
        },
        scenario: scenario.clone(),
    };
    let trace = run.trace(&scenario)?;
    let row = score(&plan, &trace, &file.normalisation, None);
    let names: Vec<String> = scenario.control.controlled.iter().map(|c| c.name.clone()).collect();
    let cols = names.iter().chain(std::iter::once(&"avg".to_string())).cloned().collect::<Vec<_>>();
    let cells = |m: &BTreeMap<String, f64>| {
        cols.iter().map(|n| format!("{:.3}", m[n] * 1e3)).collect::<Vec<_>>().join(" | ")
    };
    println!(
        "Closed loop over Zenoh on {system} ({}): ISE [1e-3 s] of the normalised tracking error (measured outputs) from {} s to the drift's start at {} s, and after its end at {} s",
        scenario.name,
        scenario.warmup_s,
        scenario.drift_start(),
        scenario.drift_end()
    );
    println!();
    let header = cols.join(" | ");
    println!("controller | model | offset-free | before drift {header} | after drift {header} | violations | held | solve ms median / p99 | versions taken / refused | commands missing / late");
    println!("{}", vec!["---"; 3 + 2 * cols.len() + 5].join(" | "));
    println!(
        "{} | {} | {} | {} | {} | {} | {} | {:.2} / {:.2} | {} / {} | {} / {}",
        row.controller,
        row.model,
        if row.offset_free { "yes" } else { "no" },
        cells(&row.ise_before_drift),
        cells(&row.ise_after_drift),
        row.violations,
        row.held,
        row.solve_ms_median,
        row.solve_ms_p99,
        row.versions_taken,
        row.versions_refused,
        run.loop_metrics.as_ref().map_or("-".into(), |m| m.commands_missing.to_string()),
        run.loop_metrics.as_ref().map_or("-".into(), |m| m.commands_late.to_string()),
    );
    println!();
    let versions: BTreeMap<u64, usize> = run.commands.iter().fold(BTreeMap::new(), |mut m, c| {
        *m.entry(c.version).or_insert(0) += 1;
        m
    });
    let published: BTreeSet<u64> =
        run.weights.iter().filter(|w| w.accepted).map(|w| w.version).chain(std::iter::once(0)).collect();
    let unknown = versions.keys().filter(|v| !published.contains(v)).count();
    println!(
        "recorded {} ({} io samples of {samples}, {} commands, {} weight updates): commands by weights version {versions:?}{}",
        demo.out.display(),
        run.io.len(),
        run.commands.len(),
        run.weights.len(),
        if unknown == 0 { String::new() } else { format!(", {unknown} version(s) never published in force") }
    );
    if let Some(m) = &run.controller_metrics {
        println!(
            "io sample to command (the controller's clock): median {:.2} ms, p99 {:.2} ms; step median {:.2} ms, p99 {:.2} ms",
            m.latency_ms_median.unwrap_or(f64::NAN),
            m.latency_ms_p99.unwrap_or(f64::NAN),
            m.solve_ms_median.unwrap_or(f64::NAN),
            m.solve_ms_p99.unwrap_or(f64::NAN)
        );
    }
    let report = adapt_recording(&recording, &file, config, &plant)?;
    println!(
        "adapt-offline on the recording: {} of {} recorded versions reproduced bit for bit{} (lifelong adapt-offline --recording {} --model {} --preset {} --adapt-between {from}:{until})",
        report.matched,
        report.recorded,
        if report.reproduced() { "" } else { " — NOT reproduced" },
        demo.out.display(),
        model_path.display(),
        demo.preset.name()
    );
    eprintln!(
        "demo finished in {:.1} s (the loop ran {:.1} s)",
        started.elapsed().as_secs_f64(),
        simulated.as_secs_f64()
    );
    if !report.reproduced() {
        bail!("the recording does not reproduce the adapter's weights: {:?}", report.mismatches.first());
    }
    Ok(())
}

/// What a closed-loop recording holds.
struct RecordedLoop {
    io: Vec<IoSample>,
    commands: Vec<PlantCommand>,
    weights: Vec<Weights>,
    loop_metrics: Option<LoopMetrics>,
    controller_metrics: Option<ControllerMetrics>,
}

impl RecordedLoop {
    fn read(recording: &Recording, plant: &PlantId) -> Result<Self> {
        fn all<M: lifelong::messages::Message>(recording: &Recording, key: String) -> Vec<M> {
            recording.on_topic(&key).filter_map(|m| decode::<M>(&m.data).ok()).collect()
        }
        let io: Vec<IoSample> = all(recording, topics::io_key(plant));
        if io.is_empty() {
            bail!("the recording holds no io sample");
        }
        Ok(Self {
            io,
            commands: all(recording, topics::command_key(plant)),
            weights: all(recording, topics::weights_key(plant)),
            loop_metrics: all(recording, topics::loop_metrics_key(plant)).pop(),
            controller_metrics: all(recording, topics::controller_metrics_key(plant)).pop(),
        })
    }

    /// The run as a closed-loop trace, scored like `lifelong control`'s rows (but on the
    /// measured outputs, which is all a recording has).
    fn trace(&self, scenario: &ControlScenario) -> Result<LoopTrace> {
        let signals = scenario.plant.system.signals();
        let index = |names: Vec<&str>, of: &[lifelong::signals::Signal]| -> Result<Vec<usize>> {
            names
                .iter()
                .map(|n| of.iter().position(|s| s.name == *n).ok_or_else(|| anyhow!("no signal {n}")))
                .collect()
        };
        let cv =
            index(scenario.control.controlled.iter().map(|c| c.name.as_str()).collect(), &signals.outputs)?;
        let mv =
            index(scenario.control.manipulated.iter().map(|m| m.name.as_str()).collect(), &signals.inputs)?;
        let mut trace = LoopTrace::default();
        let mut last: Option<Vec<f64>> = None;
        for io in &self.io {
            trace.times.push(io.t);
            trace.reference.push(scenario.setpoint_at(io.t));
            trace.outputs.push(cv.iter().map(|&c| io.y[c]).collect());
            let u: Vec<f64> = mv.iter().map(|&i| io.u[i]).collect();
            for (m, limit) in scenario.control.manipulated.iter().enumerate() {
                let rate = limit.max_rate.unwrap_or(f64::INFINITY);
                let step = last.as_ref().map_or(0.0, |l| (u[m] - l[m]).abs());
                trace.violations += usize::from(!(u[m] >= limit.min && u[m] <= limit.max && step <= rate));
            }
            last = Some(u.clone());
            trace.manipulated.push(u);
        }
        trace.solve_ms = self.commands.iter().map(|c| c.solve_ms).collect();
        trace.iterations = vec![0; trace.solve_ms.len()];
        trace.held = self.commands.iter().filter(|c| c.status.starts_with("failed")).count();
        if let Some(m) = &self.controller_metrics {
            let r = m.weights_refused;
            trace.swaps = SwapCounters {
                offered: m.weights_received,
                taken: m.versions_taken,
                not_accepted: r.not_accepted,
                invalid: r.malformed + r.dimension + r.non_finite + r.old,
                worse: r.worse,
                superseded: 0,
            };
        }
        Ok(trace)
    }
}
