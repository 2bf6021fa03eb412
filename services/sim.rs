//! `lifelong-sim`: runs reactor 2 through a drift scenario and publishes one io sample per
//! sampling period on `lifelong/<plant>/io`, and the true drifting parameters on
//! `lifelong/<plant>/truth`; with `--plants M`, a fleet of M such plants, each with its own
//! seed (and drift, with `--drift-spread`), in lockstep.

#[path = "common/mod.rs"]
mod common;

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use common::{Shutdown, ZenohArgs};
use lifelong::messages::{decode, encode, Metrics};
use lifelong::plant::System;
use lifelong::scenario::Scenario;
use lifelong::service::{SimConfig, SimCore};
use lifelong::topics::{self, PlantId, Service, Topic};
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::pubsub::Publisher;

/// Default endpoint: adapters and recorders connect here.
const LISTEN: &str = "tcp/127.0.0.1:7447";
/// Groups of a paced fleet, each publishing at its own instant of the sampling period.
const SLOTS: usize = 10;

/// Simulate a plant (reactor 2 or the quadruple tank) through a drift scenario and publish its
/// samples over Zenoh.
#[derive(Debug, Parser)]
#[command(name = "lifelong-sim", version)]
struct Args {
    /// Settings file (TOML, schemas/sim-service.schema.json); flags override it.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Scenario file (default: the benchmark drift of --system: for reactor 2 the paper's).
    #[arg(long, value_name = "FILE.toml")]
    scenario: Option<PathBuf>,
    /// The simulated plant when no scenario file names one: reactor2 or quadtank.
    #[arg(long, value_name = "SYSTEM")]
    system: Option<System>,
    /// Simulated seconds per second: 1 real time, 0 as fast as the subscribers take them.
    #[arg(long)]
    speed: Option<f64>,
    /// Simulated duration [s] (default: the scenario's).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Publish from this plant time on [s] (the run before it is simulated, not sent).
    #[arg(long, value_name = "SECONDS")]
    start: Option<f64>,
    /// Seed of the excitation and noise (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Plant id in the keys; with --plants, the prefix of the fleet's ids.
    #[arg(long, value_name = "ID")]
    plant: Option<String>,
    /// Simulate M plants, <plant>-0000 ... (plant i with seed + i).
    #[arg(long, value_name = "M")]
    plants: Option<usize>,
    /// With --plants: scale each plant's drift by a factor drawn in [1 - SPREAD, 1 + SPREAD].
    #[arg(long, value_name = "SPREAD")]
    drift_spread: Option<f64>,
    /// Publish the truth every this many samples.
    #[arg(long, value_name = "K")]
    truth_every: Option<u64>,
    /// Wait for these services' liveliness tokens before the first sample (adapter,recorder).
    #[arg(long, value_delimiter = ',', value_name = "SERVICE,...")]
    wait_for: Option<Vec<String>>,
    /// Longest wait for them [s].
    #[arg(long, value_name = "SECONDS")]
    wait_timeout: Option<f64>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn settings(args: &Args) -> Result<(SimConfig, Scenario)> {
    let mut c = match &args.config {
        Some(path) => {
            SimConfig::from_toml(&common::read_text(path)?).with_context(|| format!("{}", path.display()))?
        }
        None => SimConfig::default(),
    };
    c.scenario = args.scenario.clone().or(c.scenario);
    c.speed = args.speed.unwrap_or(c.speed);
    c.duration_s = args.duration.or(c.duration_s);
    c.start_s = args.start.unwrap_or(c.start_s);
    c.plant = args.plant.clone().unwrap_or(c.plant);
    c.plants = args.plants.or(c.plants);
    c.drift_spread = args.drift_spread.unwrap_or(c.drift_spread);
    c.truth_every = args.truth_every.unwrap_or(c.truth_every);
    c.wait_for = args.wait_for.clone().unwrap_or(c.wait_for);
    c.wait_timeout_s = args.wait_timeout.unwrap_or(c.wait_timeout_s);
    let c = c.validate()?;
    let mut scenario = match &c.scenario {
        Some(path) => toml::from_str::<Scenario>(&common::read_text(path)?)
            .with_context(|| format!("{}", path.display()))?,
        None => Scenario::benchmark(args.system.unwrap_or_default()),
    };
    if let Some(system) = args.system.filter(|&s| s != scenario.system) {
        anyhow::bail!("--system {system}, but the scenario runs {}", scenario.system);
    }
    scenario.duration_s = c.duration_s.unwrap_or(scenario.duration_s);
    scenario.seed = args.seed.unwrap_or(scenario.seed);
    Ok((c, scenario.validate()?))
}

/// One simulated plant: its run and its publishers.
struct SimulatedPlant<'a> {
    id: PlantId,
    /// Its sampling time [s].
    tau: f64,
    run: std::iter::Peekable<SimCore>,
    io: Publisher<'a>,
    truth: Publisher<'a>,
    /// Seq of the last sample published.
    last_seq: Option<u64>,
}

/// The last seq each plant's adapter has taken, from its metrics: with `--wait-for adapter`
/// the simulator ends only once the adapters have every sample, since samples still in
/// flight when a session closes are lost.
struct TakenSamples {
    seen: Arc<Mutex<HashMap<PlantId, u64>>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    /// Each plant's metrics key, declared for a cached route (see `declare_incoming_key`).
    _keys: Vec<zenoh::key_expr::KeyExpr<'static>>,
}

impl TakenSamples {
    async fn subscribe(session: &zenoh::Session, ids: &[PlantId]) -> Result<Self> {
        let seen: Arc<Mutex<HashMap<PlantId, u64>>> = Arc::default();
        let mut keys = Vec::with_capacity(ids.len());
        for id in ids {
            keys.push(common::declare_incoming_key(session, topics::metrics_key(id)).await?);
        }
        let keep = Arc::clone(&seen);
        let wanted: HashSet<PlantId> = ids.iter().cloned().collect();
        let subscriber = session
            .declare_subscriber(format!("{}/*/metrics", topics::ROOT))
            .callback(move |sample| {
                let Some((plant, Topic::Metrics)) = Topic::parse(sample.key_expr().as_str()) else { return };
                if !wanted.contains(&plant) {
                    return;
                }
                if let Ok(m) = decode::<Metrics>(&sample.payload().to_bytes()) {
                    if let Some(seq) = m.last_seq {
                        keep.lock().unwrap_or_else(std::sync::PoisonError::into_inner).insert(plant, seq);
                    }
                }
            })
            .await
            .map_err(|e| anyhow!("metrics subscriber: {e}"))?;
        Ok(Self { seen, _subscriber: subscriber, _keys: keys })
    }

    /// Waits until every plant's adapter reports `last` taken, for at most `timeout`.
    async fn wait(&self, last: &HashMap<PlantId, u64>, timeout: Duration, shutdown: &Shutdown) {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            let behind = {
                let seen = self.seen.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                last.iter().filter(|(id, &seq)| seen.get(*id).is_none_or(|&s| s < seq)).count()
            };
            if behind == 0 || shutdown.requested() {
                return;
            }
            if tokio::time::Instant::now() >= deadline {
                tracing::warn!("{behind} plant(s) not taken in full by their adapter after {timeout:?}");
                return;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

async fn run(args: Args) -> Result<()> {
    let (config, scenario) = settings(&args)?;
    let ids = config.plant_ids()?;
    let mut shutdown = Shutdown::on_signals();
    let session = common::open(common::zenoh_config(&args.zenoh, &[LISTEN], &[])?).await?;
    // A new id at every start: an adapter that sees seq start again knows the plant restarted.
    let run_id = common::now_ns();
    let mut plants = Vec::with_capacity(ids.len());
    let mut tokens = Vec::with_capacity(ids.len());
    for (i, id) in ids.iter().enumerate() {
        let member = if config.plants.is_some() {
            scenario.fleet_member(i as u64, config.drift_spread)
        } else {
            scenario.clone()
        };
        let io = common::declare_blocking_publisher(&session, topics::io_key(id)).await?;
        let truth = common::declare_blocking_publisher(&session, topics::truth_key(id)).await?;
        let skip_until = config.start_s;
        let mut run = SimCore::new(&member).with_run(run_id).peekable();
        while run.next_if(|(io, _)| io.t < skip_until - 1e-9).is_some() {}
        let tau = member.system.signals().tau;
        plants.push(SimulatedPlant { id: id.clone(), tau, run, io, truth, last_seq: None });
        let token = session
            .liveliness()
            .declare_token(topics::liveliness_key(id, Service::Sim))
            .await
            .map_err(|e| anyhow!("liveliness token: {e}"))?;
        tokens.push(token);
    }
    let waits: Vec<String> = config
        .wait_for
        .iter()
        .filter_map(|s| s.parse::<Service>().ok())
        .flat_map(|s| ids.iter().map(move |id| topics::liveliness_key(id, s)))
        .collect();
    common::wait_for_tokens(&session, &waits, Duration::from_secs_f64(config.wait_timeout_s), &shutdown)
        .await?;
    let samples = SimCore::new(&scenario).len();
    tracing::info!(
        "{} plant(s) from {}: {} samples each of scenario '{}' at speed {}",
        plants.len(),
        ids[0],
        samples,
        scenario.name,
        config.speed
    );
    let taken = match config.wait_for.iter().any(|s| s == Service::Adapter.as_str()) {
        true => Some(TakenSamples::subscribe(&session, &ids).await?),
        false => None,
    };
    let start = tokio::time::Instant::now();
    let mut published = 0u64;
    'run: while let Some(t) = plants[0].run.peek().map(|(io, _)| io.t) {
        if config.speed > 0.0 {
            let due = start + Duration::from_secs_f64((t - config.start_s).max(0.0) / config.speed);
            tokio::select! {
                () = tokio::time::sleep_until(due) => {}
                () = shutdown.wait() => break 'run,
            }
        }
        let count = plants.len();
        for (i, plant) in plants.iter_mut().enumerate() {
            if shutdown.requested() {
                break 'run;
            }
            // Paced, the plants sample at instants spread over the period, as independent
            // plants do, in SLOTS groups: a fleet is not one burst per period.
            if config.speed > 0.0 && count > 1 && i % count.div_ceil(SLOTS) == 0 && i > 0 {
                let offset = (i as f64 / count as f64) * plant.tau;
                let due =
                    start + Duration::from_secs_f64((t - config.start_s + offset).max(0.0) / config.speed);
                tokio::time::sleep_until(due).await;
            }
            let Some((io_sample, truth_sample)) = plant.run.next() else { break 'run };
            plant.last_seq = Some(io_sample.seq);
            plant
                .io
                .put(encode(&io_sample)?)
                .await
                .map_err(|e| anyhow!("publishing io of {}: {e}", plant.id))?;
            if io_sample.seq % config.truth_every == 0 {
                plant
                    .truth
                    .put(encode(&truth_sample)?)
                    .await
                    .map_err(|e| anyhow!("publishing truth of {}: {e}", plant.id))?;
            }
            published += 1;
        }
        if published % 10_000 < plants.len() as u64 {
            tracing::debug!("t = {t} s");
        }
    }
    tracing::info!("published {published} samples in {:.2} s", start.elapsed().as_secs_f64());
    if let Some(taken) = &taken {
        let last: HashMap<PlantId, u64> =
            plants.iter().filter_map(|p| Some((p.id.clone(), p.last_seq?))).collect();
        taken.wait(&last, Duration::from_secs_f64(config.wait_timeout_s), &shutdown).await;
    }
    // Publications still queued in the session leave before it closes.
    tokio::time::sleep(Duration::from_millis(500)).await;
    drop(tokens);
    drop(plants);
    common::close(session).await;
    Ok(())
}

fn main() -> ExitCode {
    common::start();
    common::serve(run(Args::parse()))
}
