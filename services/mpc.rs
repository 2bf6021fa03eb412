//! `lifelong-mpc`: the model predictive controller as a service. Subscribes to
//! `lifelong/<plant>/io` and `lifelong/<plant>/weights`, answers every io sample with a
//! command on `lifelong/<plant>/command` (congestion control Block), answers
//! `lifelong/<plant>/command/latest`, and publishes its health on `lifelong/<plant>/mpc/metrics`.
//! At start it asks the adapter's `weights/latest`, so a restarted controller resumes from the
//! weights in force; afterwards it takes each version the adapter puts in force
//! (`accepted: true`) at its next step.

#[path = "mpc/args.rs"]
mod args;

use anyhow::{anyhow, Context, Result};
use args::{Args, Settings};
use lifelong::messages::encode;
use lifelong::models::RecurrentModel;
use lifelong::service::{LogLimiter, MpcCore};
use lifelong::stats::median_p99;
use lifelong::topics::{self, PlantId, Service};
use services_common::shutdown::Shutdown;
use services_common::zenoh_config::{connect_count, zenoh_config, ZenohArgs};
use services_common::{exit, process, readiness, session, settings};
use std::collections::VecDeque;
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// Default endpoints: listen for recorders, connect to the simulator and the adapter.
const LISTEN: &str = "tcp/127.0.0.1:7449";
const CONNECT: [&str; 2] = ["tcp/127.0.0.1:7447", "tcp/127.0.0.1:7448"];
/// io samples waiting for the controller; in closed loop the plant waits for each command, so
/// more than one waits only when the plant runs open loop faster than the solves.
const IO_QUEUED: usize = 256;
/// Latencies the metrics summarise.
const LATENCIES_KEPT: usize = 1000;
/// Shortest interval between two log lines about the same kind of refusal [ms].
const LOG_INTERVAL_MS: u64 = 5_000;

/// The adapter's weights/latest, if it answers within `timeout`.
async fn latest_weights(session: &zenoh::Session, plant: &PlantId, timeout: Duration) -> Option<Vec<u8>> {
    let replies = session.get(topics::weights_latest_key(plant)).timeout(timeout).await.ok()?;
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            return Some(sample.payload().to_bytes().into_owned());
        }
    }
    None
}

async fn run(settings: Settings, zenoh: ZenohArgs) -> Result<()> {
    let Settings { config, file, scenario } = settings;
    let plant = PlantId::new(&config.plant)?;
    let mut core = MpcCore::new(&file, scenario).context("the controller refused its settings")?;
    let mut shutdown = Shutdown::on_signals();
    let started = Instant::now();
    let session = session::open(zenoh_config(&zenoh, &[LISTEN], &CONNECT)?).await?;
    let zerr = |what: &'static str| move |e| anyhow!("{what}: {e}");
    let (io_tx, mut io_rx) = mpsc::channel::<(Vec<u8>, Instant)>(IO_QUEUED);
    let dropped = Arc::new(AtomicU64::new(0));
    let io = {
        let dropped = Arc::clone(&dropped);
        session
            .declare_subscriber(topics::io_key(&plant))
            .callback(move |sample| {
                let item = (sample.payload().to_bytes().into_owned(), Instant::now());
                if io_tx.try_send(item).is_err() {
                    dropped.fetch_add(1, Ordering::Relaxed);
                }
            })
            .await
            .map_err(zerr("io subscriber"))?
    };
    // Weights are rare (one per adapter window) and each one matters.
    let (weights_tx, mut weights_rx) = mpsc::unbounded_channel::<Vec<u8>>();
    let weights = session
        .declare_subscriber(topics::weights_key(&plant))
        .callback(move |sample| {
            let _ = weights_tx.send(sample.payload().to_bytes().into_owned());
        })
        .await
        .map_err(zerr("weights subscriber"))?;
    let commands = session::declare_blocking_publisher(&session, topics::command_key(&plant)).await?;
    let metrics =
        session::declare_blocking_publisher(&session, topics::controller_metrics_key(&plant)).await?;
    let latest_key = topics::command_latest_key(&plant);
    let queries = session.declare_queryable(&latest_key).await.map_err(zerr("latest queryable"))?;
    readiness::wait_connected(&session, connect_count(&zenoh, &CONNECT), Duration::from_secs(3)).await;
    let mut log = LogLimiter::new(LOG_INTERVAL_MS);
    let now_ms = || started.elapsed().as_millis() as u64;
    match latest_weights(&session, &plant, Duration::from_secs_f64(config.latest_timeout_s)).await {
        Some(bytes) => match core.handle_weights(&bytes, true) {
            Ok(Some(version)) => tracing::info!("resuming from version {version} of weights/latest"),
            Ok(None) => tracing::info!("the adapter has no update yet: starting from the model file"),
            Err(r) => tracing::warn!("weights/latest refused ({}): {}", r.reason, r.detail),
        },
        None => tracing::info!("no answer on weights/latest: starting from the model file"),
    }
    // The token comes last: whoever sees it also sees the subscribers.
    let token = session
        .liveliness()
        .declare_token(topics::liveliness_key(&plant, Service::Mpc))
        .await
        .map_err(zerr("liveliness token"))?;
    let setup = core.controller().setup();
    tracing::info!(
        "{plant}: {} model, Np = {}, Nc = {}, manipulated {:?}, controlled {:?}",
        file.model.family(),
        setup.horizon(),
        setup.moves(),
        setup.manipulated_names(),
        setup.controlled_names()
    );
    let mut latencies: VecDeque<f64> = VecDeque::with_capacity(LATENCIES_KEPT);
    let mut published = 0u64;
    let mut tick = tokio::time::interval(Duration::from_secs_f64(config.metrics_interval_s));
    let publish_metrics = |core: &MpcCore, latencies: &VecDeque<f64>, published: u64| {
        let l: Vec<f64> = latencies.iter().copied().collect();
        let latency = (!l.is_empty()).then(|| median_p99(&l));
        encode(&core.metrics(started.elapsed().as_secs_f64(), latency, published))
    };
    loop {
        tokio::select! {
            biased;
            () = shutdown.wait() => break,
            _ = tick.tick() => {
                match publish_metrics(&core, &latencies, published) {
                    Ok(bytes) => if let Err(e) = metrics.put(bytes).await {
                        tracing::warn!("metrics not published: {e}");
                    },
                    Err(e) => tracing::error!("metrics not encoded: {e}"),
                }
            }
            // Before the samples: a version that came first is in force for the next step.
            Some(bytes) = weights_rx.recv() => {
                match core.handle_weights(&bytes, false) {
                    Ok(Some(version)) => tracing::debug!("version {version} queued"),
                    Ok(None) => {}
                    Err(r) => if let Some(n) = log.allow(&r.reason, now_ms()) {
                        tracing::warn!("weights refused ({}, {n} more since): {}", r.reason, r.detail);
                    },
                }
            }
            Some((bytes, arrived)) = io_rx.recv() => {
                let command = match core.handle_io(&bytes) {
                    Ok(command) => command,
                    Err(r) => {
                        if let Some(n) = log.allow(&r.reason, now_ms()) {
                            tracing::warn!("io sample refused ({}, {n} more since): {}", r.reason, r.detail);
                        }
                        continue;
                    }
                };
                let bytes = encode(&command).map_err(|e| anyhow!("command of seq {}: {e}", command.seq))?;
                commands.put(bytes).await.map_err(|e| anyhow!("publishing the command: {e}"))?;
                published += 1;
                if latencies.len() == LATENCIES_KEPT {
                    latencies.pop_front();
                }
                latencies.push_back(arrived.elapsed().as_secs_f64() * 1e3);
            }
            query = queries.recv_async() => {
                let Ok(query) = query else { break };
                if let Some(latest) = core.latest() {
                    match encode(latest) {
                        Ok(bytes) => if let Err(e) = query.reply(&latest_key, bytes).await {
                            tracing::warn!("{latest_key} not sent: {e}");
                        },
                        Err(e) => tracing::error!("{latest_key} not encoded: {e}"),
                    }
                }
            }
        }
    }
    let _ = io.undeclare().await;
    let _ = weights.undeclare().await;
    if let Ok(bytes) = publish_metrics(&core, &latencies, published) {
        let _ = metrics.put(bytes).await;
    }
    let c = core.counters();
    tracing::info!(
        "stopped: {} samples received, {published} commands published, version {} in force ({} taken), {} io samples dropped while the controller was busy",
        c.samples_received,
        core.controller().version(),
        core.controller().counters().taken,
        dropped.load(Ordering::Relaxed)
    );
    drop(token);
    drop((commands, metrics, queries));
    session::close(session).await;
    Ok(())
}

fn main() -> ExitCode {
    process::start();
    match settings::from_command_line::<Args>() {
        Ok((args, settings)) => process::serve(run(settings, args.common.zenoh)),
        Err(e) => exit::refused(&e),
    }
}
