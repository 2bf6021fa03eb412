//! `lifelong-adapter`: the long-running adapter. Subscribes to `lifelong/<plant>/io`, solves
//! the moving-horizon problem every N samples, publishes each update on
//! `lifelong/<plant>/weights`, answers `lifelong/<plant>/weights/latest`, publishes its health
//! on `lifelong/<plant>/metrics`, and checkpoints with each update so a restart resumes.

#[path = "common/mod.rs"]
mod common;

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use common::{Shutdown, ZenohArgs};
use lifelong::messages::{encode, RejectReason};
use lifelong::model_file::ModelFile;
use lifelong::models::RecurrentModel;
use lifelong::service::{AdapterCore, AdapterServiceConfig, LogLimiter, ServiceCheckpoint};
use lifelong::topics::{self, PlantId, Service};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use zenoh::handlers::FifoChannel;
use zenoh::qos::CongestionControl;

/// Default endpoints: listen for recorders and subscribers, connect to the simulator.
const LISTEN: &str = "tcp/127.0.0.1:7448";
const CONNECT: &str = "tcp/127.0.0.1:7447";
/// Samples buffered between Zenoh and the solver; beyond it Zenoh holds back the publisher.
const IO_QUEUE: usize = 16_384;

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
    /// Plant id in the keys.
    #[arg(long, value_name = "ID")]
    plant: Option<String>,
    /// N: samples per window.
    #[arg(long)]
    horizon: Option<usize>,
    /// μ: weight of the prior.
    #[arg(long)]
    mu: Option<f64>,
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
    c.model = args.model.clone().unwrap_or(c.model);
    c.checkpoint_dir = args.checkpoint_dir.clone().or(c.checkpoint_dir);
    c.plant = args.plant.clone().unwrap_or(c.plant);
    c.adapter.horizon = args.horizon.unwrap_or(c.adapter.horizon);
    c.adapter.mu = args.mu.unwrap_or(c.adapter.mu);
    c.adapter.adapt_between_s = args.adapt_between.or(c.adapter.adapt_between_s);
    c.metrics_interval_s = args.metrics_interval.unwrap_or(c.metrics_interval_s);
    Ok(c.validate()?)
}

fn resume(core: &mut AdapterCore, path: &Path) -> Result<()> {
    if !path.exists() {
        tracing::info!("no checkpoint at {}: starting from the model file", path.display());
        return Ok(());
    }
    let checkpoint: ServiceCheckpoint = serde_json::from_str(&common::read_text(path)?)
        .with_context(|| format!("{} is not a checkpoint", path.display()))?;
    core.restore(&checkpoint).with_context(|| format!("{} (remove it to start afresh)", path.display()))?;
    tracing::info!("resumed from {} at version {}", path.display(), checkpoint.latest.version);
    Ok(())
}

fn save(core: &AdapterCore, path: Option<&Path>) {
    let Some(path) = path else { return };
    let written = serde_json::to_vec(&core.checkpoint())
        .map_err(anyhow::Error::from)
        .and_then(|bytes| common::write_atomic(path, &bytes));
    if let Err(e) = written {
        tracing::error!("checkpoint not written: {e:#}");
    }
}

async fn run(args: Args) -> Result<()> {
    let config = settings(&args)?;
    let plant = PlantId::new(&config.plant)?;
    let file = ModelFile::from_json(&common::read_text(&config.model)?)
        .with_context(|| format!("{}", config.model.display()))?;
    let mut core = AdapterCore::new(&file, config.adapter.clone())?;
    let checkpoint = match &config.checkpoint_dir {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
            let path = dir.join(format!("{plant}.checkpoint.json"));
            resume(&mut core, &path)?;
            Some(path)
        }
        None => None,
    };
    let mut shutdown = Shutdown::on_signals();
    let session = common::open(common::zenoh_config(&args.zenoh, &[LISTEN], &[CONNECT])?).await?;
    let zerr = |what: &'static str| move |e| anyhow!("{what}: {e}");
    let samples = session
        .declare_subscriber(topics::io_key(&plant))
        .with(FifoChannel::new(IO_QUEUE))
        .await
        .map_err(zerr("io subscriber"))?;
    let weights = session
        .declare_publisher(topics::weights_key(&plant))
        .congestion_control(CongestionControl::Block)
        .await
        .map_err(zerr("weights publisher"))?;
    let metrics =
        session.declare_publisher(topics::metrics_key(&plant)).await.map_err(zerr("metrics publisher"))?;
    let latest_key = topics::weights_latest_key(&plant);
    let queries = session.declare_queryable(&latest_key).await.map_err(zerr("latest queryable"))?;
    // Declared last: whoever sees the token also sees the subscriber.
    common::wait_connected(&session, common::connect_count(&args.zenoh, &[CONNECT]), Duration::from_secs(3))
        .await;
    let token = session
        .liveliness()
        .declare_token(topics::liveliness_key(&plant, Service::Adapter))
        .await
        .map_err(zerr("liveliness token"))?;
    tracing::info!(
        "{plant}: {} model, version {}, N = {}",
        file.model.family(),
        core.latest().version,
        config.adapter.horizon
    );

    let started = Instant::now();
    let mut published = 0u64;
    let mut limiter: LogLimiter<RejectReason> = LogLimiter::new((config.log_interval_s * 1e3) as u64);
    let mut tick = tokio::time::interval(Duration::from_secs_f64(config.metrics_interval_s));
    loop {
        tokio::select! {
            biased;
            () = shutdown.wait() => break,
            sample = samples.recv_async() => {
                let Ok(sample) = sample else { break };
                match core.handle_payload(&sample.payload().to_bytes()) {
                    Ok(Some(update)) => match encode(&update) {
                        Ok(bytes) => {
                            match weights.put(bytes).await {
                                Ok(()) => published += 1,
                                Err(e) => tracing::error!("update {} not published: {e}", update.version),
                            }
                            save(&core, checkpoint.as_deref());
                        }
                        Err(e) => tracing::error!("update {} not published: {e}", update.version),
                    },
                    Ok(None) => {}
                    Err(rejected) => {
                        let now_ms = started.elapsed().as_millis() as u64;
                        if let Some(more) = limiter.allow(&rejected.reason, now_ms) {
                            tracing::warn!("{rejected} ({more} more of this kind since the last report)");
                        }
                    }
                }
            }
            query = queries.recv_async() => {
                let Ok(query) = query else { break };
                match encode(core.latest()) {
                    Ok(bytes) => {
                        if let Err(e) = query.reply(&latest_key, bytes).await {
                            tracing::warn!("latest not sent: {e}");
                        }
                    }
                    Err(e) => tracing::error!("latest not encoded: {e}"),
                }
            }
            _ = tick.tick() => {
                let m = core.metrics(started.elapsed().as_secs_f64(), published);
                if let Ok(bytes) = encode(&m) {
                    if let Err(e) = metrics.put(bytes).await {
                        tracing::warn!("metrics not sent: {e}");
                    }
                }
            }
        }
    }
    save(&core, checkpoint.as_deref());
    let m = core.metrics(started.elapsed().as_secs_f64(), published);
    if let Ok(bytes) = encode(&m) {
        let _ = metrics.put(bytes).await;
    }
    tracing::info!(
        "stopped at version {}: {} samples used, {} refused, {} updates published",
        m.version,
        m.samples_used,
        m.rejected.total(),
        published
    );
    drop(token);
    common::close(session).await;
    Ok(())
}

#[tokio::main]
async fn main() -> ExitCode {
    common::init_logging();
    common::exit_code(run(Args::parse()).await)
}
