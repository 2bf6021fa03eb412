//! `lifelong demo`: the whole system on this machine. Starts the simulator, the adapter daemon
//! and the recorder as separate processes talking Zenoh on loopback, runs the paper's drift
//! scenario as fast as they take it, fetches the final weights from `weights/latest`, and
//! prints the drift table of the adapted model; writes the recording and plots. With
//! `--closed-loop`, the controller too (see `demo_closed_loop`).

use crate::bench::procs::{bin_dir, endpoint, free_port, peer_config, spawn_service};
use crate::error_table::{cells, header, rule};
use crate::eval::read_model;
use crate::plants::{check_system, shipped_model};
use crate::plot::{adaptation_figures, line_chart, Curve, MODEL, TUNED};
use crate::simulate::read_scenario;
use anyhow::{anyhow, bail, Result};
use clap::Args;
use lifelong::adaptation::Preset;
use lifelong::data::{generate_dataset, DatasetConfig, Split};
use lifelong::evaluation::evaluate;
use lifelong::messages::{decode, IoSample, Metrics, Truth, Weights};
use lifelong::models::RecurrentModel;
use lifelong::plant::System;
use lifelong::recording::Recording;
use lifelong::scenario::Scenario;
use lifelong::stats::median_p99;
use lifelong::topics::{self, PlantId};
use services_common::session::{close, open};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Run simulator, adapter and recorder as separate processes on loopback through a plant's
/// drift scenario (reactor 2's: the paper's), then print the before / after drift table of the
/// adapted model.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The plant: reactor2 (the default) or quadtank.
    #[arg(long, value_name = "SYSTEM")]
    system: Option<System>,
    /// A scenario file instead of the plant's benchmark drift (schemas/scenario.schema.json).
    #[arg(long, value_name = "FILE.toml")]
    scenario: Option<PathBuf>,
    /// Model the adapter starts from [default: models/lstm.json; for the quadruple tank
    /// models/quadtank/lstm.json].
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// The recording.
    #[arg(long, default_value = "recordings/demo.mcap", value_name = "FILE.mcap")]
    out: PathBuf,
    /// Directory of the plots.
    #[arg(long, default_value = "recordings/demo-figures", value_name = "DIR")]
    figures: PathBuf,
    /// Simulated duration [s] [default: the scenario's, 300 s for reactor 2, 3000 s for the
    /// quadruple tank].
    #[arg(long)]
    duration: Option<f64>,
    /// The adapter updates for t in [FROM, UNTIL) seconds [default: over the scenario's
    /// drift, as the paper adapts: 100:200 for reactor 2, 1000:2000 for the quadruple tank].
    /// `0:inf` adapts all along.
    #[arg(long, value_name = "FROM:UNTIL")]
    adapt_between: Option<String>,
    /// The adapter's settings: `default` (the setting the scenario suite chose) or `paper`
    /// (μ = 0.1, N = 10).
    #[arg(long, default_value = "default", value_name = "NAME")]
    preset: Preset,
    /// Simulator speed: 0 as fast as the subscribers take the samples, 1 real time.
    #[arg(long, default_value_t = 0.0)]
    speed: f64,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 110.0)]
    timeout: f64,
    /// Close the loop: the simulator in closed loop (lifelong-sim --control external), the
    /// adapter, the controller (lifelong-mpc) and the recorder as four processes, through a
    /// closed-loop scenario (--scenario, default scenarios/control/<system>.toml: setpoint
    /// and disturbance steps, the drift, measurement noise); prints the tracking table of the
    /// run, the commands recorded by weights version, and whether the recording reproduces
    /// the adapter's weights as `lifelong adapt-offline` does.
    #[arg(long)]
    closed_loop: bool,
}

/// The final weights, after the adapter has taken all `samples`.
/// The plant id a demo runs under: the default one for reactor 2, the plant's name for others.
pub(crate) fn demo_plant(system: System) -> Result<PlantId> {
    match system {
        System::Reactor2 => Ok(PlantId::default()),
        other => PlantId::new(other.name()).map_err(|e| anyhow!("{e}")),
    }
}

/// The adapter's command line in a demo: `model` for `plant`, its checkpoints under `work`,
/// listening on the first of `ports` and connected to the simulator's, the second, with its
/// updates over `adapt_between` ("FROM:UNTIL") in the setting `preset`.
pub(crate) fn adapter_args(
    model: &Path,
    plant: &PlantId,
    work: &Path,
    [port, sim_port]: [u16; 2],
    adapt_between: String,
    preset: Preset,
) -> Vec<String> {
    [
        "--model".into(),
        model.display().to_string(),
        "--plant".into(),
        plant.to_string(),
        "--checkpoint-dir".into(),
        work.join("checkpoint").display().to_string(),
        "--listen".into(),
        endpoint(port),
        "--connect".into(),
        endpoint(sim_port),
        "--metrics-interval".into(),
        "0.25".into(),
        "--adapt-between".into(),
        adapt_between,
        "--preset".into(),
        preset.name().to_string(),
    ]
    .into()
}

async fn final_weights(
    session: &zenoh::Session,
    plant: &PlantId,
    samples: u64,
) -> Result<(Weights, Metrics)> {
    let metrics = session
        .declare_subscriber(topics::metrics_key(plant))
        .await
        .map_err(|e| anyhow!("metrics subscriber: {e}"))?;
    let deadline = Instant::now() + Duration::from_secs(30);
    let last = loop {
        let m = tokio::time::timeout(Duration::from_secs(5), metrics.recv_async())
            .await
            .map_err(|_| anyhow!("no metrics from the adapter"))?
            .map_err(|e| anyhow!("metrics: {e}"))?;
        let m: Metrics = decode(&m.payload().to_bytes())?;
        if m.samples_received >= samples {
            break m;
        }
        if Instant::now() >= deadline {
            bail!("the adapter received {} of {samples} samples", m.samples_received);
        }
    };
    let replies = session
        .get(topics::weights_latest_key(plant))
        .timeout(Duration::from_secs(3))
        .await
        .map_err(|e| anyhow!("query latest: {e}"))?;
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            return Ok((decode(&sample.payload().to_bytes())?, last));
        }
    }
    bail!("no answer from {}", topics::weights_latest_key(plant))
}

/// How long a service may take to finish its files and exit on SIGTERM.
const STOP_TIMEOUT: Duration = Duration::from_secs(10);

pub fn run(args: DemoArgs) -> Result<()> {
    if args.closed_loop {
        return crate::demo_closed_loop::run(crate::demo_closed_loop::ClosedLoopDemo {
            system: args.system,
            scenario: args.scenario,
            model: args.model,
            out: args.out,
            duration: args.duration,
            preset: args.preset,
            speed: args.speed,
            timeout: args.timeout,
        });
    }
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(demo(args))
}

async fn demo(args: DemoArgs) -> Result<()> {
    let started = Instant::now();
    let scenario = match &args.scenario {
        Some(path) => read_scenario(path)?,
        None => Scenario::benchmark(args.system.unwrap_or_default()),
    };
    let system = scenario.system;
    if let Some(asked) = args.system.filter(|&a| a != system) {
        bail!("--system {asked}, but the scenario runs {system}");
    }
    let model_path = args.model.clone().unwrap_or_else(|| shipped_model(system, "lstm"));
    let file = read_model(&model_path)?;
    check_system(&file, Some(system))?;
    let duration = args.duration.unwrap_or(scenario.duration_s);
    let [from, until] = scenario.adaptation_interval();
    let adapt_between = args.adapt_between.clone().unwrap_or_else(|| format!("{from}:{until}"));
    // Reactor 2 keeps the default id of every service; another plant is named after itself.
    let plant = demo_plant(system)?;
    let bin_dir = bin_dir()?;
    let work = std::env::temp_dir().join(format!("lifelong-demo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(work.join("checkpoint"))?;
    if let Some(dir) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let (sim_port, adapter_port) = (free_port()?, free_port()?);
    let s = |v: &str| v.to_string();
    // The simulator first: it listens, and the others connect to it at once.
    let mut sim = spawn_service(
        &bin_dir,
        &work,
        "sim",
        &[
            vec![
                s("--listen"),
                endpoint(sim_port),
                s("--speed"),
                args.speed.to_string(),
                s("--duration"),
                duration.to_string(),
                s("--wait-for"),
                s("adapter,recorder"),
                s("--plant"),
                plant.to_string(),
            ],
            match &args.scenario {
                Some(path) => vec![s("--scenario"), path.display().to_string()],
                None => vec![s("--system"), system.to_string()],
            },
        ]
        .concat(),
    )?;
    let adapter_args =
        adapter_args(&model_path, &plant, &work, [adapter_port, sim_port], adapt_between, args.preset);
    let mut adapter = spawn_service(&bin_dir, &work, "adapter", &adapter_args)?;
    let mut recorder = spawn_service(
        &bin_dir,
        &work,
        "recorder",
        &[
            s("--plant"),
            plant.to_string(),
            s("--out"),
            args.out.display().to_string(),
            s("--connect"),
            format!("{},{}", endpoint(sim_port), endpoint(adapter_port)),
        ],
    )?;
    let session = open(peer_config(adapter_port)?).await?;
    let samples = (duration / file.signals.tau).round() as u64;
    eprintln!("demo: simulator, adapter and recorder running ({samples} samples, speed {})", args.speed);
    // Blocking waits, off the runtime's other workers.
    tokio::task::block_in_place(|| sim.wait_success(Duration::from_secs_f64(args.timeout)))?;
    let simulated = started.elapsed();
    let (latest, metrics) = final_weights(&session, &plant, samples).await?;
    close(session).await;
    tokio::task::block_in_place(|| adapter.stop(STOP_TIMEOUT).and_then(|()| recorder.stop(STOP_TIMEOUT)))?;
    let _ = std::fs::remove_dir_all(&work);
    let run_time = started.elapsed();

    let mut adapted = file.clone();
    adapted
        .model
        .set_params(&latest.theta)
        .map_err(|e| anyhow!("the latest weights do not fit the model: {e}"))?;
    let dataset = generate_dataset(&DatasetConfig::benchmark(system, file.provenance.data_seed));
    let measure = &dataset.manifest.normalisation;
    let washout = dataset.manifest.washout_samples;
    let (test, drift) = (&dataset.sequences[Split::Test as usize], &dataset.sequences[Split::Drift as usize]);
    println!(
        "Drift table (MSE [1e-5] of the normalised outputs, {} model, adapter preset {})",
        file.model.family(),
        args.preset.name()
    );
    let before = evaluate(&file, test, measure, washout)?;
    println!("| model | scenario | {} |\n| --- | --- | {} |", header(&before), rule(&before));
    println!("| unadapted | before drift | {} |", cells(&before));
    println!("| unadapted | after drift | {} |", cells(&evaluate(&file, drift, measure, washout)?));
    println!(
        "| adapted (version {}) | after drift | {} |",
        latest.version,
        cells(&evaluate(&adapted, drift, measure, washout)?)
    );
    println!(
        "| adapted (version {}) | before drift | {} |",
        latest.version,
        cells(&evaluate(&adapted, test, measure, washout)?)
    );

    let recording = Recording::from_bytes(&std::fs::read(&args.out)?)?;
    let summary = recording.summary();
    let count = |key: String| summary.channels.iter().find(|c| c.topic == key).map_or(0, |c| c.messages);
    let io_recorded = count(topics::io_key(&plant));
    let io_times: HashMap<u64, u64> = recording
        .on_topic(&topics::io_key(&plant))
        .filter_map(|m| decode::<IoSample>(&m.data).ok().map(|io| (io.seq, m.log_time)))
        .collect();
    let updates: Vec<(u64, Weights)> = recording
        .on_topic(&topics::weights_key(&plant))
        .filter_map(|m| decode(&m.data).ok().map(|w| (m.log_time, w)))
        .collect();
    let latency: Vec<f64> = updates
        .iter()
        .filter_map(|(t, w)| io_times.get(&w.seq_end).map(|t0| t.saturating_sub(*t0) as f64 * 1e-6))
        .collect();
    println!();
    println!(
        "{samples} samples simulated and taken by the adapter in {:.1} s; {} updates (median solve {:.2} ms); services stopped after {:.1} s",
        simulated.as_secs_f64(),
        metrics.windows_solved,
        metrics.median_solve_ms.unwrap_or(f64::NAN),
        run_time.as_secs_f64() + 0.0,
    );
    let (median, p99) = median_p99(&latency);
    println!("io sample to weight update (Zenoh timestamps): median {median:.2} ms, p99 {p99:.2} ms");
    println!(
        "recorded {} ({} messages; {io_recorded} io of {samples} published, {} weight updates)",
        args.out.display(),
        summary.messages,
        updates.len()
    );
    write_figures(&args.figures, &plant, &file, &adapted, &drift[0], &recording, &updates)?;
    eprintln!("demo finished in {:.1} s", started.elapsed().as_secs_f64());
    Ok(())
}

fn write_figures(
    dir: &Path,
    plant: &PlantId,
    unadapted: &lifelong::model_file::ModelFile,
    adapted: &lifelong::model_file::ModelFile,
    sequence: &lifelong::data::Sequence,
    recording: &Recording,
    updates: &[(u64, Weights)],
) -> Result<()> {
    adaptation_figures(dir, "demo_drift_000", unadapted, adapted, "adapted by the daemon", sequence)?;
    let truth: Vec<Truth> =
        recording.on_topic(&topics::truth_key(plant)).filter_map(|m| decode::<Truth>(&m.data).ok()).collect();
    let names: std::collections::BTreeSet<&String> = truth.iter().flat_map(|t| t.params.keys()).collect();
    for name in names {
        let points: Vec<(f64, f64)> =
            truth.iter().filter_map(|t| t.params.get(name).map(|v| (t.t, *v))).collect();
        let curve = [Curve { label: format!("{name} (truth topic)"), color: MODEL, dashed: false, points }];
        let path = dir.join(format!("demo_{}.png", name.to_lowercase()));
        line_chart(&path, &format!("{name} as published by the simulator"), "t [s]", name, &curve)?;
    }
    let cost = |f: fn(&Weights) -> Option<f64>| -> Vec<(f64, f64)> {
        updates.iter().filter_map(|(_, w)| f(w).map(|c| (w.t, c.max(1e-12).log10()))).collect()
    };
    let curves = [
        Curve {
            label: "before the update".into(),
            color: MODEL,
            dashed: false,
            points: cost(|w| w.cost_before),
        },
        Curve {
            label: "after the update".into(),
            color: TUNED,
            dashed: false,
            points: cost(|w| w.cost_after),
        },
    ];
    line_chart(
        &dir.join("demo_window_cost.png"),
        "Window cost of each update",
        "t [s]",
        "log10 cost",
        &curves,
    )?;
    eprintln!("wrote the plots into {}", dir.display());
    Ok(())
}
