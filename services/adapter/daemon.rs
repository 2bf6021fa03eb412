//! The adapter daemon's event loop state: each plant's publishers and token, and what to do
//! with each event of the fleet, each query and each metrics period.

use anyhow::{anyhow, Result};
use lifelong::export::{export, ExportError, ExportFormat};
use lifelong::messages::{
    encode, FleetStatus, MessageError, ModelInForce, RejectReason, Weights, PROTOCOL_VERSION,
};
use lifelong::models::RecurrentModel;
use lifelong::service::{Fleet, FleetEvent, LogLimiter};
use lifelong::topics::{self, PlantId, PlantPattern, Service};
use services_common::process::FreePageRelease;
use services_common::session;
use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::key_expr::KeyExpr;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;

use crate::plant_state::PlantStates;

/// Longest wait for a subscriber before a resumed plant's weights are published again.
const REPUBLISH_WAIT: Duration = Duration::from_secs(3);
/// For this long after the start, an update waits for a subscriber to be heard before it is
/// published (a restarted adapter's subscribers reconnect in that time).
const SUBSCRIBER_GRACE: Duration = Duration::from_secs(1);

/// A plant's side of the session: its publishers, its liveliness token, what it published.
pub struct PlantOutlet {
    /// The plant's samples key, declared for a cached route (see `declare_incoming_key`).
    _io_key: KeyExpr<'static>,
    weights: Publisher<'static>,
    metrics: Publisher<'static>,
    latest_key: KeyExpr<'static>,
    model_key: KeyExpr<'static>,
    _token: LivelinessToken,
    published: u64,
}

/// The daemon's state in the event loop.
pub struct Daemon {
    session: zenoh::Session,
    fleet: Arc<Fleet>,
    states: PlantStates,
    outlets: HashMap<PlantId, PlantOutlet>,
    name: PlantId,
    pattern: PlantPattern,
    workers: usize,
    started: Instant,
    published: u64,
    limiter: LogLimiter<RejectReason>,
    free_pages: FreePageRelease,
}

impl Daemon {
    /// A daemon serving `pattern` with `fleet`, logging a kind of bad sample at most once per
    /// `log_interval_ms`.
    pub fn new(
        session: zenoh::Session,
        fleet: Arc<Fleet>,
        states: PlantStates,
        (name, pattern): (PlantId, PlantPattern),
        workers: usize,
        log_interval_ms: u64,
    ) -> Self {
        Self {
            session,
            fleet,
            states,
            outlets: HashMap::new(),
            name,
            pattern,
            workers,
            started: Instant::now(),
            published: 0,
            limiter: LogLimiter::new(log_interval_ms),
            free_pages: FreePageRelease::new(),
        }
    }

    /// Updates published since the start.
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Writes every plant's checkpoint (at the end: the windows in progress included).
    pub fn save_all(&self) {
        for plant in self.fleet.plants() {
            self.fleet.with_core(&plant, |core| self.states.save(&plant, core));
        }
    }

    /// Acts on one event of the fleet: a plant's publishers, an update out, a refusal logged.
    pub async fn handle(&mut self, event: FleetEvent) -> Result<()> {
        match event {
            FleetEvent::Joined { plant, version } => self.joined(plant, version).await?,
            FleetEvent::Refused { plant, reason } => {
                tracing::error!("{plant}: refused, its samples are ignored: {reason}");
            }
            FleetEvent::Update { plant, weights, payload, arrived } => {
                // Updates travel apart from the joins and may overtake them.
                self.joined(plant.clone(), 0).await?;
                let Some(outlet) = self.outlets.get_mut(&plant) else { return Ok(()) };
                // Just started, subscribers may still be declaring themselves to this session.
                let grace = self.started + SUBSCRIBER_GRACE;
                while Instant::now() < grace
                    && !outlet.weights.matching_status().await.is_ok_and(|m| m.matching())
                {
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
                match payload {
                    Ok(bytes) => match outlet.weights.put(bytes).await {
                        Ok(()) => {
                            outlet.published += 1;
                            self.published += 1;
                            self.fleet.record_latency(arrived.elapsed());
                        }
                        Err(e) => tracing::error!("{plant}: update {} not published: {e}", weights.version),
                    },
                    Err(e) => tracing::error!("{plant}: update {} not published: {e}", weights.version),
                }
            }
            FleetEvent::Rejected { plant, rejected } => {
                let now_ms = self.started.elapsed().as_millis() as u64;
                if let Some(more) = self.limiter.allow(&rejected.reason, now_ms) {
                    tracing::warn!("{plant}: {rejected} ({more} more of this kind since the last report)");
                }
            }
        }
        Ok(())
    }

    /// A new plant: its publishers and token; a resumed plant's weights in force are published
    /// again, so that a subscriber sees every version even if the adapter stopped between
    /// checkpointing an update and publishing it.
    async fn joined(&mut self, plant: PlantId, version: u64) -> Result<()> {
        if self.outlets.contains_key(&plant) {
            return Ok(());
        }
        let zerr = |what: &'static str| move |e| anyhow!("{what}: {e}");
        let io_key = session::declare_incoming_key(&self.session, topics::io_key(&plant)).await?;
        let weights = session::declare_blocking_publisher(&self.session, topics::weights_key(&plant)).await?;
        let metrics_key =
            self.session.declare_keyexpr(topics::metrics_key(&plant)).await.map_err(zerr("metrics key"))?;
        let metrics = self.session.declare_publisher(metrics_key).await.map_err(zerr("metrics publisher"))?;
        let latest_key = KeyExpr::try_from(topics::weights_latest_key(&plant)).map_err(zerr("latest key"))?;
        let model_key = KeyExpr::try_from(topics::model_key(&plant)).map_err(zerr("model key"))?;
        let token = self
            .session
            .liveliness()
            .declare_token(topics::liveliness_key(&plant, Service::Adapter))
            .await
            .map_err(zerr("liveliness token"))?;
        if version > 0 {
            if let Some(Ok(bytes)) = self.fleet.with_core(&plant, |core| encode(&core.latest())) {
                tokio::spawn(publish_again(self.session.clone(), plant.clone(), bytes));
            }
        }
        if self.outlets.len() < 4 {
            tracing::info!("{plant}: serving, version {version}");
        }
        self.outlets.insert(
            plant,
            PlantOutlet {
                _io_key: io_key,
                weights,
                metrics,
                latest_key,
                model_key,
                _token: token,
                published: 0,
            },
        );
        Ok(())
    }

    /// Answers a `weights/latest` or a `model` query for every plant it names; a `model` query
    /// with `format=onnx` is answered with the ONNX graph of the model in force, one with an
    /// unknown format with an error reply naming it.
    pub async fn answer(&self, query: zenoh::query::Query) {
        for (plant, outlet) in &self.outlets {
            let (key, bytes) = if query.key_expr().intersects(&outlet.latest_key) {
                (&outlet.latest_key, self.fleet.with_core(plant, |core| encode(&core.latest())))
            } else if query.key_expr().intersects(&outlet.model_key) {
                let format = match model_format(query.parameters().get("format")) {
                    Ok(format) => format,
                    Err(e) => {
                        if let Err(e) = query.reply_err(e.to_string()).await {
                            tracing::warn!("{plant}: refusal of a model query not sent: {e}");
                        }
                        return;
                    }
                };
                let in_force = self.fleet.with_core(plant, |core| self.model_in_force(&core.latest()));
                (&outlet.model_key, in_force.map(|m| m.and_then(|m| model_bytes(&m, format))))
            } else {
                continue;
            };
            match bytes {
                Some(Ok(bytes)) => {
                    if let Err(e) = query.reply(key, bytes).await {
                        tracing::warn!("{plant}: {key} not sent: {e}");
                    }
                }
                Some(Err(e)) => tracing::error!("{plant}: {key} not encoded: {e}"),
                None => {}
            }
        }
    }

    /// The model file with the weights of `latest`.
    fn model_in_force(&self, latest: &Weights) -> Result<ModelInForce, MessageError> {
        let mut file = self.states.file().clone();
        file.model
            .set_params(&latest.theta)
            .map_err(|e| MessageError::Invalid { field: "theta", reason: e.to_string() })?;
        Ok(ModelInForce { version: latest.version, seq_end: latest.seq_end, t: latest.t, file })
    }

    /// Every plant's metrics, and the fleet status; then, if no window was solved in the last
    /// period after some were, the allocator's free pages go back to the system.
    pub async fn publish_metrics(&mut self) {
        let uptime = self.started.elapsed().as_secs_f64();
        for (plant, outlet) in &self.outlets {
            if let Some(Ok(bytes)) =
                self.fleet.with_core(plant, |core| encode(&core.metrics(uptime, outlet.published)))
            {
                if let Err(e) = outlet.metrics.put(bytes).await {
                    tracing::warn!("{plant}: metrics not sent: {e}");
                }
            }
        }
        let stats = self.fleet.stats();
        let latency = |i: usize| stats.latency_ms.map(|l| l[i]);
        let status = FleetStatus {
            protocol_version: PROTOCOL_VERSION,
            adapter: self.name.to_string(),
            plants_pattern: self.pattern.to_string(),
            uptime_s: uptime,
            workers: self.workers as u64,
            plants: stats.plants as u64,
            plants_refused: stats.refused as u64,
            samples_received: stats.received,
            backlog: stats.backlog,
            windows_solved: stats.windows,
            weights_published: self.published,
            window_latency_ms_median: latency(0),
            window_latency_ms_p99: latency(1),
            window_latency_ms_max: latency(2),
        };
        if let Ok(bytes) = encode(&status) {
            if let Err(e) = self.session.put(topics::fleet_key(&self.name), bytes).await {
                tracing::warn!("fleet status not sent: {e}");
            }
        }
        self.free_pages.after_period(stats.windows, stats.backlog);
    }
}

/// The format a `model` query asks for with its `format` parameter: `None` for the JSON
/// message (no parameter, or `format=json`), else an export format (`format=onnx`).
fn model_format(parameter: Option<&str>) -> Result<Option<ExportFormat>, ExportError> {
    match parameter {
        None | Some("json") => Ok(None),
        Some(name) => name.parse().map(Some),
    }
}

/// The answer to a `model` query: the JSON message, or the model file in force exported, its
/// version in the export's metadata; the export is in physical units.
fn model_bytes(in_force: &ModelInForce, format: Option<ExportFormat>) -> Result<Vec<u8>, MessageError> {
    match format {
        None => encode(in_force),
        Some(format) => export(&in_force.file, format, false, in_force.version)
            .map_err(|e| MessageError::Invalid { field: "format", reason: e.to_string() }),
    }
}

/// Publishes a resumed plant's weights in force again once a subscriber is there (or after
/// [`REPUBLISH_WAIT`]): the adapter may have stopped between checkpointing an update and
/// publishing it, and a subscriber connecting to the restarted adapter must not miss it.
async fn publish_again(session: zenoh::Session, plant: PlantId, bytes: Vec<u8>) {
    let publisher = session
        .declare_publisher(topics::weights_key(&plant))
        .congestion_control(CongestionControl::Block)
        .await;
    let Ok(publisher) = publisher else { return };
    let deadline = tokio::time::Instant::now() + REPUBLISH_WAIT;
    while tokio::time::Instant::now() < deadline
        && !publisher.matching_status().await.is_ok_and(|m| m.matching())
    {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    if let Err(e) = publisher.put(bytes).await {
        tracing::warn!("{plant}: weights in force not published again: {e}");
    }
}
