//! The Zenoh link cut under running services: the simulator and the adapter are clients of a
//! router process, which is stopped mid-run (once with SIGTERM, once with SIGKILL) and
//! restarted on the same port. Zenoh clients reconnect by themselves (connect/retry: from 1 s,
//! doubling to 4 s, by default); the adapter, never restarted, counts each hole in seq as a
//! gap, restarts its window, and publishes updates again once samples return.

mod support;

use lifelong::messages::{decode, Metrics, Weights};
use lifelong::topics::{self, PlantId, Service};
use std::path::Path;
use std::time::Duration;
use support::{ep, free_port, shipped, wait_token, Proc, Signal};
use zenoh::handlers::{FifoChannelHandler, RingChannel};
use zenoh::sample::Sample;

const ADAPTER: &str = env!("CARGO_BIN_EXE_lifelong-adapter");
const SIM: &str = env!("CARGO_BIN_EXE_lifelong-sim");
const RECORDER: &str = env!("CARGO_BIN_EXE_lifelong-recorder");
/// Guard on each wait; the whole test takes about 15 s.
const LONG: Duration = Duration::from_secs(40);
/// How long the router stays down.
const DOWN: Duration = Duration::from_millis(1500);

/// A router: the recorder in router mode, on `endpoint` only.
fn router(endpoint: &str, dir: &Path, n: usize) -> Proc {
    let out = dir.join(format!("router-{n}.mcap")).display().to_string();
    Proc::spawn(RECORDER, &["--mode", "router", "--listen", endpoint, "--connect", "", "--out", &out], dir)
}

/// A client session of the test, opened once the router listens.
async fn client(endpoint: &str) -> zenoh::Session {
    let deadline = tokio::time::Instant::now() + LONG;
    loop {
        let mut c = zenoh::Config::default();
        c.insert_json5("mode", "\"client\"").unwrap();
        c.insert_json5("scouting/multicast/enabled", "false").unwrap();
        c.insert_json5("scouting/gossip/enabled", "false").unwrap();
        c.insert_json5("listen/endpoints", "[]").unwrap();
        c.insert_json5("connect/endpoints", &serde_json::to_string(&[endpoint]).unwrap()).unwrap();
        match zenoh::open(c).await {
            Ok(s) => return s,
            Err(e) => assert!(tokio::time::Instant::now() < deadline, "router not up: {e}"),
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// Waits for an update with a version above `after`.
async fn update_after(sub: &zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>, after: u64) -> Weights {
    let deadline = tokio::time::Instant::now() + LONG;
    loop {
        let sample = tokio::time::timeout_at(deadline, sub.recv_async())
            .await
            .unwrap_or_else(|_| panic!("no update after version {after}"))
            .unwrap();
        let w: Weights = decode(&sample.payload().to_bytes()).unwrap();
        if w.version > after {
            return w;
        }
    }
}

/// Waits for metrics counting at least `gaps` gaps.
async fn metrics_with_gaps(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::RingChannelHandler<Sample>>,
    gaps: u64,
) -> Metrics {
    let deadline = tokio::time::Instant::now() + LONG;
    loop {
        let sample = tokio::time::timeout_at(deadline, sub.recv_async())
            .await
            .unwrap_or_else(|_| panic!("no metrics with {gaps} gaps"))
            .unwrap();
        let m: Metrics = decode(&sample.payload().to_bytes()).unwrap();
        if m.gaps >= gaps {
            return m;
        }
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn the_adapter_rides_out_router_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let endpoint = ep(free_port());
    let mut r = router(&endpoint, dir.path(), 0);
    let viewer = client(&endpoint).await;
    let weights = viewer.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    let metrics =
        viewer.declare_subscriber(topics::metrics_key(&plant)).with(RingChannel::new(4)).await.unwrap();
    let model = shipped("models/lstm.json").display().to_string();
    let client_args = ["--mode", "client", "--connect", &endpoint];
    let mut args = client_args.to_vec();
    args.extend(["--model", &model, "--metrics-interval", "0.2"]);
    let mut adapter = Proc::spawn(ADAPTER, &args, dir.path());
    wait_token(&viewer, &topics::liveliness_key(&plant, Service::Adapter), LONG).await;
    // 40 plant seconds per second: 400 samples/s, 40 windows/s; long enough for both cuts.
    let mut args = client_args.to_vec();
    args.extend(["--speed", "40", "--duration", "1200", "--wait-for", "adapter"]);
    let mut sim = Proc::spawn(SIM, &args, dir.path());

    let mut last = update_after(&weights, 2).await;
    for (cut, signal) in [Signal::Terminate, Signal::Kill].into_iter().enumerate() {
        let status = r.signal(signal).await;
        assert!(signal == Signal::Kill || status.success(), "router: {status}; log:\n{}", r.log());
        // The last update that got through before the cut.
        let mut before = last.clone();
        while let Ok(Some(sample)) = weights.try_recv() {
            before = decode(&sample.payload().to_bytes()).unwrap();
        }
        tokio::time::sleep(DOWN).await;
        r = router(&endpoint, dir.path(), cut + 1);
        let restarted = std::time::Instant::now();
        let m = metrics_with_gaps(&metrics, cut as u64 + 1).await;
        let back = restarted.elapsed();
        // An update solved after the gap was counted: the window restarted there, a warm-up
        // of 100 samples and a window of 10 later, past a hole of at least one sample.
        last = update_after(&weights, m.version).await;
        assert!(last.version > before.version, "{} after {}", last.version, before.version);
        assert!(last.seq_end >= before.seq_end + 111, "{} after {}", last.seq_end, before.seq_end);
        assert!(adapter.running() && sim.running(), "a service stopped at cut {cut}");
        eprintln!(
            "link cut {signal:?}: samples back {back:.1?} after the restart, update {} {:.1?} after it",
            last.version,
            restarted.elapsed()
        );
    }
    // The freshest metrics: the ring holds the last few, one every 0.2 s.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let mut m = metrics_with_gaps(&metrics, 2).await;
    while let Ok(Some(sample)) = metrics.try_recv() {
        m = decode(&sample.payload().to_bytes()).unwrap();
    }
    assert_eq!(m.gaps, 2, "{m:?}");
    assert_eq!(m.samples_received, m.samples_used + m.rejected.total());
    assert!(m.version >= last.version, "{m:?}");
    sim.stop().await;
    adapter.stop().await;
    r.stop().await;
    eprintln!("link cut: {m:?}");
}
