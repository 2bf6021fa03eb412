//! `lifelong-sim --control external`: one plant in closed loop. Each sample goes out on
//! `lifelong/<plant>/io`; the command answering it (`lifelong/<plant>/command`) sets the
//! manipulated inputs of the next one. The simulator waits for that command at most
//! `command_timeout_s` after publishing the sample (paced, until the next sample is due at
//! least); past it, it holds the last command and counts the sample missing, so a controller
//! that died never stops the plant. Its record of the loop goes out on
//! `lifelong/<plant>/sim/metrics`.

use anyhow::{anyhow, bail, Result};
use lifelong::experiment::closed_loop::ControlScenario;
use lifelong::messages::encode;
use lifelong::service::{LogLimiter, LoopSimCore, SimConfig};
use lifelong::topics::{self, PlantId, PlantPattern, Service};
use services_common::shutdown::Shutdown;
use services_common::zenoh_config::{zenoh_config, ZenohArgs};
use services_common::{readiness, session};
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::Instant;

/// Default endpoint: the adapter, the controller and the recorder connect here.
const LISTEN: &str = "tcp/127.0.0.1:7447";
/// Commands waiting to be looked at; in closed loop one comes per sample.
const COMMANDS_QUEUED: usize = 64;
/// Shortest interval between two log lines about the same kind of refused command [ms].
const LOG_INTERVAL_MS: u64 = 5_000;

/// Applies or refuses one command payload, logging refusals at most once per kind per interval.
fn take(core: &mut LoopSimCore, payload: &[u8], log: &mut LogLimiter<&'static str>, started: Instant) {
    if let Err(r) = core.command(payload) {
        if let Some(n) = log.allow(&r.reason, started.elapsed().as_millis() as u64) {
            tracing::warn!("command refused ({}, {n} more since): {}", r.reason, r.detail);
        }
    }
}

pub async fn run(config: SimConfig, scenario: ControlScenario, zenoh: ZenohArgs) -> Result<()> {
    if config.start_s > 0.0 {
        bail!("--start is not available in closed loop: the run starts at t = 0");
    }
    let plant = PlantId::new(&config.plant)?;
    let mut shutdown = Shutdown::on_signals();
    let session = session::open(zenoh_config(&zenoh, &[LISTEN], &[])?).await?;
    let run_id = session::now_ns();
    let mut core = LoopSimCore::new(&scenario).with_run(run_id);
    let io = session::declare_blocking_publisher(&session, topics::io_key(&plant)).await?;
    let truth = session::declare_blocking_publisher(&session, topics::truth_key(&plant)).await?;
    let metrics = session::declare_blocking_publisher(&session, topics::loop_metrics_key(&plant)).await?;
    let (tx, mut commands) = mpsc::channel::<Vec<u8>>(COMMANDS_QUEUED);
    let _subscriber = session
        .declare_subscriber(topics::command_key(&plant))
        .callback(move |sample| {
            // A full queue means a flood: what is dropped would be refused anyway.
            let _ = tx.try_send(sample.payload().to_bytes().into_owned());
        })
        .await
        .map_err(|e| anyhow!("command subscriber: {e}"))?;
    let token = session
        .liveliness()
        .declare_token(topics::liveliness_key(&plant, Service::Sim))
        .await
        .map_err(|e| anyhow!("liveliness token: {e}"))?;
    let services: Vec<Service> = config.wait_for.iter().filter_map(|s| s.parse().ok()).collect();
    let waits: Vec<String> = services.iter().map(|&s| topics::liveliness_key(&plant, s)).collect();
    let every_plant = PlantPattern::new("*")?;
    let queries: Vec<String> = services.iter().map(|&s| every_plant.liveliness_key_expr(s)).collect();
    let wait = Duration::from_secs_f64(config.wait_timeout_s);
    readiness::wait_for_tokens(&session, &queries, &waits, wait, &shutdown).await?;
    tracing::info!(
        "{plant} in closed loop: {} samples of scenario '{}' at speed {}, command timeout {} s",
        core.len(),
        scenario.name,
        config.speed,
        config.command_timeout_s
    );
    let started = Instant::now();
    let timeout = Duration::from_secs_f64(config.command_timeout_s);
    let period = Duration::from_secs_f64(config.metrics_interval_s);
    let mut log = LogLimiter::new(LOG_INTERVAL_MS);
    let mut last_metrics = started;
    let mut sent: Option<Instant> = None;
    loop {
        let next = core.next_time();
        if let (Some(t), true) = (next, config.speed > 0.0) {
            let due = started + Duration::from_secs_f64(t / config.speed);
            tokio::select! {
                () = tokio::time::sleep_until(due) => {}
                () = shutdown.wait() => break,
            }
        }
        // The command answering the last sample, until the deadline (after the last sample
        // too, so that every command is counted).
        if let Some(sent) = sent {
            let deadline = sent + timeout;
            while !core.answered() {
                tokio::select! {
                    biased;
                    () = shutdown.wait() => break,
                    payload = commands.recv() => match payload {
                        Some(payload) => take(&mut core, &payload, &mut log, started),
                        None => break,
                    },
                    () = tokio::time::sleep_until(deadline) => break,
                }
            }
        }
        while let Ok(payload) = commands.try_recv() {
            take(&mut core, &payload, &mut log, started);
        }
        if shutdown.requested() {
            break;
        }
        if last_metrics.elapsed() >= period {
            metrics
                .put(encode(&core.metrics(started.elapsed().as_secs_f64()))?)
                .await
                .map_err(|e| anyhow!("publishing the loop metrics: {e}"))?;
            last_metrics = Instant::now();
        }
        let Some((io_sample, truth_sample)) = core.next_sample() else { break };
        io.put(encode(&io_sample)?).await.map_err(|e| anyhow!("publishing io of {plant}: {e}"))?;
        if io_sample.seq % config.truth_every == 0 {
            truth
                .put(encode(&truth_sample)?)
                .await
                .map_err(|e| anyhow!("publishing truth of {plant}: {e}"))?;
        }
        sent = Some(Instant::now());
    }
    metrics
        .put(encode(&core.metrics(started.elapsed().as_secs_f64()))?)
        .await
        .map_err(|e| anyhow!("publishing the loop metrics: {e}"))?;
    let c = core.counters();
    tracing::info!(
        "published {} samples in {:.2} s; commands: {} received, {} applied, {} late, {} missing, {} refused",
        c.published,
        started.elapsed().as_secs_f64(),
        c.received,
        c.applied,
        c.late,
        c.missing,
        c.refused.malformed + c.refused.dimension + c.refused.non_finite + c.refused.other_run
    );
    // Publications still queued in the session leave before it closes.
    tokio::time::sleep(Duration::from_millis(500)).await;
    drop(token);
    drop((io, truth, metrics));
    session::close(session).await;
    Ok(())
}
