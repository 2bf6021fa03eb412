//! `lifelong-sim`: runs reactor 2 through a drift scenario and publishes one io sample per
//! sampling period on `lifelong/<plant>/io`, and the true drifting parameters on
//! `lifelong/<plant>/truth`; with `--plants M`, a fleet of M such plants, each with its own
//! seed (and drift, with `--drift-spread`), in lockstep. With `--control external`, one plant
//! in closed loop: its manipulated inputs from the controller's `lifelong/<plant>/command`.

#[path = "sim/args.rs"]
mod args;
#[path = "sim/external.rs"]
mod external;

use anyhow::{anyhow, Result};
use args::Args;
use lifelong::messages::{decode, encode, Metrics};
use lifelong::scenario::Scenario;
use lifelong::service::{SimConfig, SimCore};
use lifelong::topics::{self, PlantId, PlantPattern, Service, Topic};
use services_common::shutdown::Shutdown;
use services_common::zenoh_config::{zenoh_config, ZenohArgs};
use services_common::{exit, process, readiness, session, settings};
use std::collections::{HashMap, HashSet};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::pubsub::Publisher;

/// Default endpoint: adapters and recorders connect here.
const LISTEN: &str = "tcp/127.0.0.1:7447";
/// Groups of a paced fleet, each publishing at its own instant of the sampling period.
const SLOTS: usize = 10;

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
            keys.push(session::declare_incoming_key(session, topics::metrics_key(id)).await?);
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

async fn run(config: SimConfig, scenario: Scenario, zenoh: ZenohArgs) -> Result<()> {
    let ids = config.plant_ids()?;
    let mut shutdown = Shutdown::on_signals();
    let session = session::open(zenoh_config(&zenoh, &[LISTEN], &[])?).await?;
    // A new id at every start: an adapter that sees seq start again knows the plant restarted.
    let run_id = session::now_ns();
    let mut plants = Vec::with_capacity(ids.len());
    let mut tokens = Vec::with_capacity(ids.len());
    for (i, id) in ids.iter().enumerate() {
        let member = if config.plants.is_some() {
            scenario.fleet_member(i as u64, config.drift_spread)
        } else {
            scenario.clone()
        };
        let io = session::declare_blocking_publisher(&session, topics::io_key(id)).await?;
        let truth = session::declare_blocking_publisher(&session, topics::truth_key(id)).await?;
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
    let services: Vec<Service> = config.wait_for.iter().filter_map(|s| s.parse().ok()).collect();
    let waits: Vec<String> =
        services.iter().flat_map(|&s| ids.iter().map(move |id| topics::liveliness_key(id, s))).collect();
    // One subscription for every plant's token of a service: a fleet waits no longer than one plant.
    let every_plant = PlantPattern::new("*")?;
    let queries: Vec<String> = services.iter().map(|&s| every_plant.liveliness_key_expr(s)).collect();
    let wait = Duration::from_secs_f64(config.wait_timeout_s);
    readiness::wait_for_tokens(&session, &queries, &waits, wait, &shutdown).await?;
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
    session::close(session).await;
    Ok(())
}

fn main() -> ExitCode {
    process::start();
    match settings::from_command_line::<Args>() {
        Ok((args, (config, _, Some(control)))) => {
            process::serve(external::run(config, control, args.common.zenoh))
        }
        Ok((args, (config, scenario, None))) => process::serve(run(config, scenario, args.common.zenoh)),
        Err(e) => exit::refused(&e),
    }
}
