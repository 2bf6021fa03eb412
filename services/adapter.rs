//! `lifelong-adapter`: the long-running adapter. Subscribes to `lifelong/<plant>/io` of one plant
//! or of every plant matching `--plants`, solves each plant's moving-horizon problem every N
//! samples on a bounded pool of workers, publishes each update on `lifelong/<plant>/weights`,
//! answers `lifelong/<plant>/weights/latest`, publishes each plant's health on
//! `lifelong/<plant>/metrics` and its own on `lifelong/<name>/fleet`, and checkpoints each plant
//! before publishing its update, so a restart (even after SIGKILL) resumes where it stopped.

#[path = "common/mod.rs"]
mod common;

#[path = "adapter/daemon.rs"]
mod daemon;
#[path = "adapter/plant_state.rs"]
mod plant_state;

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use common::{Shutdown, ZenohArgs};
use daemon::Daemon;
use lifelong::model_file::ModelFile;
use lifelong::models::RecurrentModel;
use lifelong::service::{AdapterServiceConfig, Fleet, FleetEvent, FleetSettings};
use lifelong::topics::{self, PlantId, Service, Topic};
use plant_state::PlantStates;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use zenoh::sample::SampleKind;

/// Default endpoints: listen for recorders and subscribers, connect to the simulator.
const LISTEN: &str = "tcp/127.0.0.1:7448";
const CONNECT: &str = "tcp/127.0.0.1:7447";
/// Updates waiting to be published before the workers wait. An LSTM update is about 22 KB (its
/// weights and their encoding), so a full queue holds 0.7 MB; publishing one takes tens of µs,
/// so a longer queue would only hold memory.
const UPDATES_QUEUED: usize = 32;

/// Adapt a plant model online from the samples published over Zenoh.
#[derive(Debug, Parser)]
#[command(name = "lifelong-adapter", version)]
struct Args {
    /// Settings file (TOML, schemas/adapter-service.schema.json); flags override it.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Model file to start from (default: models/lstm.json).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Directory of the checkpoint, written with every update and resumed from at start.
    #[arg(long, value_name = "DIR")]
    checkpoint_dir: Option<PathBuf>,
    /// Plant id in the keys, for one plant.
    #[arg(long, value_name = "ID", conflicts_with = "plants")]
    plant: Option<String>,
    /// Serve every plant matching this pattern, '*' standing for any characters
    /// (e.g. 'reactor2-*'); several adapters share a fleet by disjoint patterns.
    #[arg(long, value_name = "PATTERN")]
    plants: Option<String>,
    /// Name of this adapter: the key of its fleet status, lifelong/<NAME>/fleet.
    #[arg(long, value_name = "NAME")]
    name: Option<String>,
    /// Worker threads solving windows (default: one per core).
    #[arg(long, value_name = "W")]
    workers: Option<usize>,
    /// Write checkpoints without fsync: they survive the adapter being killed, not a power
    /// loss (for large fleets).
    #[arg(long)]
    no_fsync: bool,
    /// Named adapter settings to start from, before the flags below: `default` (the setting
    /// the scenario suite chose: split readout prior, Huber's loss, a prior that follows the
    /// measurement noise and the validation gate) or `paper` (the paper's μ = 0.1, N = 10).
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    preset: Option<lifelong::adaptation::Preset>,
    /// N: samples per window.
    #[arg(long)]
    horizon: Option<usize>,
    /// μ: weight of the prior.
    #[arg(long)]
    mu: Option<f64>,
    /// Count the window's residuals by Huber's loss with this threshold K (in units of their
    /// running median size) instead of squaring them: a model that is already right then stays
    /// so while the plant does not move (0.1 is a good start).
    #[arg(long, value_name = "K")]
    huber: Option<f64>,
    /// Update only for samples at t in [FROM, UNTIL) seconds (e.g. 100:200, the paper's drift);
    /// default: always.
    #[arg(long, value_name = "FROM:UNTIL", value_parser = lifelong::service::parse_seconds_interval)]
    adapt_between: Option<[f64; 2]>,
    /// Period of the metrics [s].
    #[arg(long, value_name = "SECONDS")]
    metrics_interval: Option<f64>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn settings(args: &Args) -> Result<AdapterServiceConfig> {
    let mut c = match &args.config {
        Some(path) => AdapterServiceConfig::from_toml(&common::read_text(path)?)
            .with_context(|| format!("{}", path.display()))?,
        None => AdapterServiceConfig::default(),
    };
    if let Some(preset) = args.preset {
        c.adapter = preset.config();
    }
    c.model = args.model.clone().unwrap_or(c.model);
    c.checkpoint_dir = args.checkpoint_dir.clone().or(c.checkpoint_dir);
    c.plant = args.plant.clone().unwrap_or(c.plant);
    c.plants = args.plants.clone().or(c.plants);
    c.name = args.name.clone().unwrap_or(c.name);
    c.workers = args.workers.unwrap_or(c.workers);
    c.checkpoint_fsync &= !args.no_fsync;
    c.adapter.horizon = args.horizon.unwrap_or(c.adapter.horizon);
    c.adapter.mu = args.mu.unwrap_or(c.adapter.mu);
    if let Some(k) = args.huber {
        c.adapter.loss = lifelong::adaptation::WindowLoss::huber(k);
    }
    c.adapter.adapt_between_s = args.adapt_between.or(c.adapter.adapt_between_s);
    c.metrics_interval_s = args.metrics_interval.unwrap_or(c.metrics_interval_s);
    Ok(c.validate()?)
}

async fn run(args: Args) -> Result<()> {
    let config = settings(&args)?;
    let pattern = config.pattern()?;
    let name = PlantId::new(&config.name)?;
    let file = ModelFile::from_json(&common::read_text(&config.model)?)
        .with_context(|| format!("{}", config.model.display()))?;
    let family = file.model.family();
    let states = PlantStates::new(file, config.clone())?;
    // Joins come from Zenoh's threads and must not wait; updates come from the workers, which
    // wait when the publishing falls behind, so no queue grows without bound.
    let (joins_tx, mut joins) = mpsc::unbounded_channel();
    let (updates_tx, mut updates) = mpsc::channel(UPDATES_QUEUED);
    let fleet = {
        let (open, save) = (states.clone(), states.clone());
        Arc::new(Fleet::new(
            FleetSettings { workers: config.worker_count(), backlog: config.backlog },
            Box::new(move |plant| {
                open.open(plant).map_err(|e| lifelong::service::CoreRefusal::new(format!("{e:#}")))
            }),
            Box::new(move |plant, core| save.save(plant, core)),
            Box::new(move |event| {
                let _ = match event {
                    FleetEvent::Joined { .. } | FleetEvent::Refused { .. } => joins_tx.send(event).is_ok(),
                    _ => updates_tx.blocking_send(event).is_ok(),
                };
            }),
        ))
    };
    // One plant named: its checkpoint is read now, and one that does not fit fails the start.
    if let Some(plant) = pattern.single() {
        fleet.join(&plant).map_err(|e| anyhow!(e))?;
    }
    let mut shutdown = Shutdown::on_signals();
    let session = common::open(common::zenoh_config(&args.zenoh, &[LISTEN], &[CONNECT])?).await?;
    let zerr = |what: &'static str| move |e| anyhow!("{what}: {e}");
    let samples = {
        let (fleet, pattern) = (Arc::clone(&fleet), pattern.clone());
        session
            .declare_subscriber(pattern.key_expr(Topic::Io))
            .callback(move |sample| {
                let arrived = Instant::now();
                if let Some((plant, Topic::Io)) = Topic::parse(sample.key_expr().as_str()) {
                    if pattern.matches(&plant) {
                        fleet.submit(&plant, sample.payload().to_bytes().into_owned(), arrived);
                    }
                }
            })
            .await
            .map_err(zerr("io subscriber"))?
    };
    // A simulator announces its plants: their states are made before their first sample, and
    // their tokens show the simulator it can start.
    let discovery = {
        let (fleet, pattern) = (Arc::clone(&fleet), pattern.clone());
        session
            .liveliness()
            .declare_subscriber(pattern.liveliness_key_expr(Service::Sim))
            .history(true)
            .callback(move |sample| {
                if sample.kind() != SampleKind::Put {
                    return;
                }
                if let Some((plant, Service::Sim)) = topics::parse_liveliness_key(sample.key_expr().as_str())
                {
                    if pattern.matches(&plant) {
                        let _ = fleet.join(&plant);
                    }
                }
            })
            .await
            .map_err(zerr("liveliness subscriber"))?
    };
    let queries = session
        .declare_queryable(pattern.key_expr(Topic::WeightsLatest))
        .await
        .map_err(zerr("latest queryable"))?;
    let model_queries =
        session.declare_queryable(pattern.key_expr(Topic::Model)).await.map_err(zerr("model queryable"))?;
    // Tokens come after: whoever sees one also sees the subscriber.
    common::wait_connected(&session, common::connect_count(&args.zenoh, &[CONNECT]), Duration::from_secs(3))
        .await;
    let workers = config.worker_count();
    tracing::info!("{pattern}: {family} model, N = {}, {workers} workers", config.adapter.horizon);
    let log_interval_ms = (config.log_interval_s * 1e3) as u64;
    let mut daemon =
        Daemon::new(session.clone(), Arc::clone(&fleet), states, (name, pattern), workers, log_interval_ms);
    let mut tick = tokio::time::interval(Duration::from_secs_f64(config.metrics_interval_s));
    loop {
        tokio::select! {
            biased;
            () = shutdown.wait() => break,
            // Before the updates, which may always be ready under load.
            _ = tick.tick() => daemon.publish_metrics().await,
            Some(event) = joins.recv() => daemon.handle(event).await?,
            query = queries.recv_async() => {
                let Ok(query) = query else { break };
                daemon.answer(query).await;
            }
            query = model_queries.recv_async() => {
                let Ok(query) = query else { break };
                daemon.answer(query).await;
            }
            Some(event) = updates.recv() => daemon.handle(event).await?,
        }
    }
    // No more samples in; what was received is solved and published, then every plant saved.
    let _ = samples.undeclare().await;
    let _ = discovery.undeclare().await;
    let stopping = Arc::clone(&fleet);
    let mut stopped = tokio::task::spawn_blocking(move || stopping.shutdown());
    // The workers finish what they hold and wait on the updates queue meanwhile.
    loop {
        tokio::select! {
            done = &mut stopped => {
                done.context("stopping the workers")?;
                break;
            }
            Some(event) = updates.recv() => daemon.handle(event).await?,
            Some(event) = joins.recv() => daemon.handle(event).await?,
        }
    }
    while let Ok(event) = joins.try_recv().or_else(|_| updates.try_recv()) {
        daemon.handle(event).await?;
    }
    daemon.save_all();
    daemon.publish_metrics().await;
    let stats = fleet.stats();
    tracing::info!(
        "stopped: {} plant(s), {} samples received, {} windows, {} updates published",
        stats.plants,
        stats.received,
        stats.windows,
        daemon.published()
    );
    drop(daemon);
    common::close(session).await;
    Ok(())
}

fn main() -> ExitCode {
    common::start();
    common::serve(run(Args::parse()))
}
