//! `lifelong-replay`: republishes a recording's messages on their keys, at the recorded pace
//! times `--rate` (0: as fast as the subscribers take them), with topic selection, a start
//! offset, looping and a progress bar showing the recording time.

#[path = "replay/args.rs"]
mod args;

use anyhow::{anyhow, Context, Result};
use args::{Args, ReplaySettings};
use indicatif::{ProgressBar, ProgressStyle};
use lifelong::recording::Recording;
use lifelong::topics;
use services_common::shutdown::Shutdown;
use services_common::zenoh_config::{zenoh_config, ZenohArgs};
use services_common::{exit, process, readiness, session, settings};
use std::collections::HashMap;
use std::process::ExitCode;
use std::time::Duration;
use zenoh::key_expr::KeyExpr;
use zenoh::qos::CongestionControl;

/// Default endpoint: the simulator's, which replay stands in for.
const LISTEN: &str = "tcp/127.0.0.1:7447";

async fn run(settings: ReplaySettings, zenoh: ZenohArgs) -> Result<()> {
    let plant = &settings.plant;
    let bytes = std::fs::read(&settings.recording)
        .with_context(|| format!("cannot read {}", settings.recording.display()))?;
    let recording =
        Recording::from_bytes(&bytes).with_context(|| format!("{}", settings.recording.display()))?;
    let filters: Vec<KeyExpr<'static>> = settings
        .topics
        .iter()
        .map(|t| KeyExpr::try_from(t.clone()).map_err(|e| anyhow!("--topics {t}: {e}")))
        .collect::<Result<_>>()?;
    let selected = |topic: &str| {
        filters.is_empty() || KeyExpr::try_from(topic).is_ok_and(|k| filters.iter().any(|f| f.intersects(&k)))
    };
    let first = recording.messages().iter().map(|m| m.log_time).min().unwrap_or(0);
    let from = first + (settings.start_offset_s * 1e9) as u64;
    let messages: Vec<_> =
        recording.messages().iter().filter(|m| m.log_time >= from && selected(&m.topic)).collect();
    let last = messages.iter().map(|m| m.log_time).max().unwrap_or(from);
    tracing::info!("{} messages to replay from {}", messages.len(), settings.recording.display());

    let mut shutdown = Shutdown::on_signals();
    let session = session::open(zenoh_config(&zenoh, &[LISTEN], &[])?).await?;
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
        .declare_token(topics::liveliness_key(plant, topics::Service::Replay))
        .await
        .map_err(|e| anyhow!("liveliness token: {e}"))?;
    let waits: Vec<String> = settings.wait_for.iter().map(|&s| topics::liveliness_key(plant, s)).collect();
    let wait = settings.wait_timeout;
    // Each awaited token is a key expression of its own, and its own subscription.
    readiness::wait_for_tokens(&session, &waits, &waits, wait, &shutdown).await?;
    if !waits.is_empty() {
        let all: Vec<_> = publishers.values().collect();
        readiness::wait_for_subscribers(&all, wait).await?;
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
            if settings.rate > 0.0 {
                let due = start + Duration::from_secs_f64(offset_ns as f64 * 1e-9 / settings.rate);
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
        if !settings.repeat {
            break;
        }
    }
    bar.finish_and_clear();
    tracing::info!("replayed {sent} messages");
    tokio::time::sleep(Duration::from_millis(500)).await;
    drop(token);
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
