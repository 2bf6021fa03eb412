//! Section 3: the delay from the simulator's put to a subscriber's callback on loopback: the
//! receive time less the sample's Zenoh timestamp (both on this machine's clock). The samples
//! are paced at 100 Hz so that the figure is the transport's latency, not a queue draining.

use super::procs::{endpoint, free_port, peer_config, spawn_service, WorkDir};
use super::stats::{median_p99, print_table};
use super::Sizes;
use anyhow::{anyhow, bail, Result};
use lifelong::topics::{self, PlantId};
use serde::Serialize;
use services_common::readiness::wait_connected;
use services_common::session::{close, now_ns, open};
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

/// Simulated seconds per second: 10 samples per simulated second, so 100 Hz.
const SPEED: f64 = 10.0;
const PLANT: &str = "bench-latency";

#[derive(Debug, Clone, Serialize)]
pub struct LatencyFigures {
    /// Publication rate [Hz].
    pub rate_hz: f64,
    pub published: u64,
    pub received: u64,
    pub median_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
}

pub fn run(sizes: &Sizes, bin_dir: &Path) -> Result<LatencyFigures> {
    let work = WorkDir::new("latency")?;
    let plant = PlantId::new(PLANT)?;
    let published = sizes.latency_samples;
    let duration_s = published as f64 / 10.0;
    let rate_hz = SPEED * 10.0;
    eprintln!("latency: {published} io samples at {rate_hz} Hz ({:.1} s)", published as f64 / rate_hz);
    let port = free_port()?;
    let s = |v: &str| v.to_string();
    let mut sim = spawn_service(
        bin_dir,
        work.path(),
        "sim",
        &[
            s("--listen"),
            endpoint(port),
            s("--speed"),
            SPEED.to_string(),
            s("--duration"),
            duration_s.to_string(),
            s("--plant"),
            plant.to_string(),
            // It starts once our token says the subscriber is declared.
            s("--wait-for"),
            s("recorder"),
            s("--wait-timeout"),
            s("30"),
        ],
    )?;
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let (tx, rx) = mpsc::channel::<(u64, Option<u64>)>();
    let (session, subscriber, token) = runtime.block_on(async {
        let session = open(peer_config(port)?).await?;
        // The callback stamps the arrival before anything else runs.
        let subscriber = session
            .declare_subscriber(topics::io_key(&plant))
            .callback(move |sample| {
                let received = now_ns();
                let sent = sample.timestamp().map(|t| t.get_time().as_nanos());
                let _ = tx.send((received, sent));
            })
            .await
            .map_err(|e| anyhow!("subscriber: {e}"))?;
        wait_connected(&session, 1, Duration::from_secs(10)).await;
        let token = session
            .liveliness()
            .declare_token(topics::liveliness_key(&plant, topics::Service::Recorder))
            .await
            .map_err(|e| anyhow!("liveliness token: {e}"))?;
        anyhow::Ok((session, subscriber, token))
    })?;
    sim.wait_success(Duration::from_secs_f64(duration_s / SPEED + 40.0))?;
    drop(token);
    runtime.block_on(async {
        let _ = subscriber.undeclare().await;
        close(session).await;
    });
    let stamps: Vec<(u64, Option<u64>)> = rx.try_iter().collect();
    let mut latencies = Vec::with_capacity(stamps.len());
    for (received, sent) in &stamps {
        let Some(sent) = sent else {
            bail!("an io sample without a Zenoh timestamp: the simulator runs without timestamping")
        };
        latencies.push((*received as i128 - *sent as i128) as f64 * 1e-6);
    }
    if latencies.is_empty() {
        bail!("no io sample arrived from lifelong-sim on {}", endpoint(port));
    }
    let (median_ms, p99_ms) = median_p99(&latencies);
    let figures = LatencyFigures {
        rate_hz,
        published,
        received: latencies.len() as u64,
        median_ms,
        p99_ms,
        max_ms: latencies.iter().copied().fold(f64::MIN, f64::max),
    };
    print(&figures);
    Ok(figures)
}

fn print(f: &LatencyFigures) {
    print_table(
        "io sample latency on loopback (lifelong-sim → in-process subscriber; receive time − Zenoh timestamp)",
        &["rate", "received", "median ms", "p99 ms", "max ms"],
        &[vec![
            format!("{:.0} Hz", f.rate_hz),
            format!("{} of {}", f.received, f.published),
            format!("{:.3}", f.median_ms),
            format!("{:.3}", f.p99_ms),
            format!("{:.3}", f.max_ms),
        ]],
    );
}
