//! `lifelong-adapter`: the long-running adapter. Subscribes to `lifelong/<plant>/io` of one plant
//! or of every plant matching `--plants`, solves each plant's moving-horizon problem every N
//! samples on a bounded pool of workers, publishes each update on `lifelong/<plant>/weights`,
//! answers `lifelong/<plant>/weights/latest`, publishes each plant's health on
//! `lifelong/<plant>/metrics` and its own on `lifelong/<name>/fleet`, and checkpoints each plant
//! before publishing its update, so a restart (even after SIGKILL) resumes where it stopped.

#[path = "adapter/args.rs"]
mod args;
#[path = "adapter/daemon.rs"]
mod daemon;
#[path = "adapter/plant_state.rs"]
mod plant_state;

use anyhow::{anyhow, Context, Result};
use args::Args;
use daemon::Daemon;
use lifelong::model_file::ModelFile;
use lifelong::models::RecurrentModel;
use lifelong::service::{AdapterServiceConfig, Fleet, FleetEvent, FleetSettings};
use lifelong::topics::{self, PlantId, Service, Topic};
use plant_state::PlantStates;
use services_common::files::read_text;
use services_common::shutdown::Shutdown;
use services_common::zenoh_config::{connect_count, zenoh_config, ZenohArgs};
use services_common::{exit, process, readiness, session, settings};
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

async fn run(config: AdapterServiceConfig, zenoh: ZenohArgs) -> Result<()> {
    let pattern = config.pattern()?;
    let name = PlantId::new(&config.name)?;
    let file = ModelFile::from_json(&read_text(&config.model)?)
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
    let session = session::open(zenoh_config(&zenoh, &[LISTEN], &[CONNECT])?).await?;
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
    readiness::wait_connected(&session, connect_count(&zenoh, &[CONNECT]), Duration::from_secs(3)).await;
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
    session::close(session).await;
    Ok(())
}

fn main() -> ExitCode {
    process::start();
    match settings::from_command_line::<Args>() {
        Ok((args, config)) => process::serve(run(config, args.common.zenoh)),
        Err(e) => exit::refused(&e),
    }
}
