//! `lifelong-replay`: republishes a recording's messages on their keys, at the recorded pace
//! times `--rate` (0: as fast as the subscribers take them), with topic selection, a start
//! offset, looping and a progress bar showing the recording time.

#[path = "common/mod.rs"]
mod common;

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use common::{Shutdown, ZenohArgs};
use indicatif::{ProgressBar, ProgressStyle};
use lifelong::recording::Recording;
use lifelong::topics::{self, PlantId, Service};
use std::collections::HashMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use zenoh::key_expr::KeyExpr;
use zenoh::qos::CongestionControl;

/// Default endpoint: the simulator's, which replay stands in for.
const LISTEN: &str = "tcp/127.0.0.1:7447";

/// Republish a recording over Zenoh.
#[derive(Debug, Parser)]
#[command(name = "lifelong-replay", version, args_override_self = true)]
struct Args {
    /// Settings file (TOML): the flags below by name, e.g. `max_size = 100000000`; flags given
    /// on the command line win.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// The recording.
    #[arg(value_name = "FILE.mcap")]
    recording: PathBuf,
    /// Pace relative to the recording: 1 as recorded, 2 twice as fast, 0 as fast as possible.
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Start again from the beginning at the end, until stopped.
    #[arg(long = "loop")]
    repeat: bool,
    /// Skip the first SECONDS of the recording.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    start_offset: f64,
    /// Replay only topics matching these key expressions, comma-separated (default: all).
    #[arg(long, value_delimiter = ',', value_name = "KEYEXPR,...")]
    topics: Vec<String>,
    /// Wait for these services' liveliness tokens first (e.g. adapter).
    #[arg(long, value_delimiter = ',', value_name = "SERVICE,...")]
    wait_for: Vec<String>,
    /// Longest wait for them [s].
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS")]
    wait_timeout: f64,
    /// Plant id of the liveliness tokens.
    #[arg(long, value_name = "ID", default_value = topics::DEFAULT_PLANT)]
    plant: String,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

async fn run(args: Args) -> Result<()> {
    if !(args.rate.is_finite()
        && args.rate >= 0.0
        && args.start_offset.is_finite()
        && args.start_offset >= 0.0)
    {
        anyhow::bail!("--rate and --start-offset must be finite and >= 0");
    }
    let plant = PlantId::new(&args.plant)?;
    let bytes = std::fs::read(&args.recording)
        .with_context(|| format!("cannot read {}", args.recording.display()))?;
    let recording = Recording::from_bytes(&bytes).with_context(|| format!("{}", args.recording.display()))?;
    let filters: Vec<KeyExpr<'static>> = args
        .topics
        .iter()
        .map(|t| KeyExpr::try_from(t.clone()).map_err(|e| anyhow!("--topics {t}: {e}")))
        .collect::<Result<_>>()?;
    let selected = |topic: &str| {
        filters.is_empty() || KeyExpr::try_from(topic).is_ok_and(|k| filters.iter().any(|f| f.intersects(&k)))
    };
    let first = recording.messages().iter().map(|m| m.log_time).min().unwrap_or(0);
    let from = first + (args.start_offset * 1e9) as u64;
    let messages: Vec<_> =
        recording.messages().iter().filter(|m| m.log_time >= from && selected(&m.topic)).collect();
    let last = messages.iter().map(|m| m.log_time).max().unwrap_or(from);
    tracing::info!("{} messages to replay from {}", messages.len(), args.recording.display());

    let mut shutdown = Shutdown::on_signals();
    let session = common::open(common::zenoh_config(&args.zenoh, &[LISTEN], &[])?).await?;
    let mut publishers = HashMap::new();
    for m in &messages {
        if !publishers.contains_key(m.topic.as_str()) {
            let p = session
                .declare_publisher(m.topic.clone())
                .congestion_control(CongestionControl::Block)
                .await
                .map_err(|e| anyhow!("publisher {}: {e}", m.topic))?;
            publishers.insert(m.topic.as_str(), p);
        }
    }
    let token = session
        .liveliness()
        .declare_token(topics::liveliness_key(&plant, Service::Replay))
        .await
        .map_err(|e| anyhow!("liveliness token: {e}"))?;
    let waits: Vec<String> = args
        .wait_for
        .iter()
        .map(|s| s.parse::<Service>().map(|s| topics::liveliness_key(&plant, s)).map_err(|e| anyhow!(e)))
        .collect::<Result<_>>()?;
    let wait = Duration::from_secs_f64(args.wait_timeout);
    common::wait_for_tokens(&session, &waits, wait, &shutdown).await?;
    if !waits.is_empty() {
        let all: Vec<_> = publishers.values().collect();
        common::wait_for_subscribers(&all, wait).await?;
    }

    let bar = ProgressBar::new(last.saturating_sub(from) / 1_000_000);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {msg} [{elapsed_precise}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut sent = 0u64;
    'passes: loop {
        let start = tokio::time::Instant::now();
        for m in &messages {
            if shutdown.requested() {
                break 'passes;
            }
            let offset_ns = m.log_time - from;
            if args.rate > 0.0 {
                let due = start + Duration::from_secs_f64(offset_ns as f64 * 1e-9 / args.rate);
                tokio::select! {
                    () = tokio::time::sleep_until(due) => {}
                    () = shutdown.wait() => break 'passes,
                }
            }
            if let Some(p) = publishers.get(m.topic.as_str()) {
                p.put(m.data.clone()).await.map_err(|e| anyhow!("publishing {}: {e}", m.topic))?;
                sent += 1;
            }
            if sent % 100 == 0 {
                bar.set_position(offset_ns / 1_000_000);
                bar.set_message(format!("t = {:.1} s, {sent} sent", offset_ns as f64 * 1e-9));
            }
        }
        if !args.repeat {
            break;
        }
    }
    bar.finish_and_clear();
    tracing::info!("replayed {sent} messages");
    tokio::time::sleep(Duration::from_millis(500)).await;
    drop(token);
    common::close(session).await;
    Ok(())
}

fn main() -> ExitCode {
    common::start();
    common::serve(run(common::parse_with_config()))
}
