//! Why registering a large fleet over Zenoh costs the square of its size, without any of
//! lifelong's code: one Zenoh session declares, for N plants, the key expressions a
//! `lifelong-adapter` declares for each (`lifelong/<plant>/io`, a publisher on
//! `lifelong/<plant>/weights` and one on `lifelong/<plant>/metrics`, a liveliness token), with
//! the simulator's wildcard subscribers on a second session connected to it, and times them;
//! then the same number of key expressions declared by one session alone, with no peer and no
//! subscriber. Both grow with N² where the plants' keys are siblings under `lifelong/`.
//!
//! Run with `cargo bench --bench zenoh_declarations [-- N...]` (default 1000 2000 4000).
//! Loopback only: the sessions listen and connect on 127.0.0.1, multicast and gossip off.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where the declaring session listens.
const PORT: u16 = 17_531;
/// How long the second session may take to see every token.
const SIGHT_BOUND: Duration = Duration::from_secs(600);

fn config(listen: &[u16], connect: &[u16]) -> zenoh::Config {
    let endpoints = |ports: &[u16]| {
        let list: Vec<String> = ports.iter().map(|p| format!("\"tcp/127.0.0.1:{p}\"")).collect();
        format!("[{}]", list.join(","))
    };
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "false".to_string()),
        ("listen/endpoints", endpoints(listen)),
        ("connect/endpoints", endpoints(connect)),
    ] {
        config.insert_json5(key, &value).unwrap_or_else(|e| panic!("zenoh config {key}: {e}"));
    }
    config
}

async fn open(config: zenoh::Config) -> zenoh::Session {
    zenoh::open(config).await.unwrap_or_else(|e| panic!("a Zenoh session on loopback: {e}"))
}

/// The adapter's declarations for `plants` plants, as `services/adapter/daemon.rs` makes them,
/// with the simulator's subscribers on a connected peer: seconds to declare them all, and to
/// the peer's sight of every token.
async fn adapter_declarations(plants: usize) -> (f64, f64) {
    let adapter = open(config(&[PORT], &[])).await;
    let sim = open(config(&[], &[PORT])).await;
    let seen = Arc::new(AtomicUsize::new(0));
    let counter = seen.clone();
    let tokens = sim
        .liveliness()
        .declare_subscriber("lifelong/*/alive/adapter")
        .callback(move |_| {
            counter.fetch_add(1, Ordering::Relaxed);
        })
        .await
        .expect("a liveliness subscriber");
    let metrics = sim.declare_subscriber("lifelong/*/metrics").callback(|_| {}).await.expect("a subscriber");
    let io = adapter.declare_subscriber("lifelong/*/io").callback(|_| {}).await.expect("a subscriber");
    tokio::time::sleep(Duration::from_millis(500)).await;
    let started = Instant::now();
    let mut kept = Vec::with_capacity(plants);
    for i in 0..plants {
        let plant = format!("idle-{i:05}");
        let declare = |key: String| adapter.declare_keyexpr(key);
        let io_key = declare(format!("lifelong/{plant}/io")).await.expect("a key");
        let weights = adapter
            .declare_publisher(declare(format!("lifelong/{plant}/weights")).await.expect("a key"))
            .await
            .expect("a publisher");
        let metrics = adapter
            .declare_publisher(declare(format!("lifelong/{plant}/metrics")).await.expect("a key"))
            .await
            .expect("a publisher");
        let token = adapter
            .liveliness()
            .declare_token(format!("lifelong/{plant}/alive/adapter"))
            .await
            .expect("a token");
        kept.push((io_key, weights, metrics, token));
    }
    let declared = started.elapsed().as_secs_f64();
    while seen.load(Ordering::Relaxed) < plants && started.elapsed() < SIGHT_BOUND {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let sighted = started.elapsed().as_secs_f64();
    drop((kept, tokens, metrics, io));
    close(sim).await;
    close(adapter).await;
    (declared, sighted)
}

/// Seconds for one session with no peer and no subscriber to declare `keys` key expressions
/// `lifelong/<plant>/io`.
async fn keys_alone(keys: usize) -> f64 {
    let session = open(config(&[], &[])).await;
    let started = Instant::now();
    let mut kept = Vec::with_capacity(keys);
    for i in 0..keys {
        kept.push(session.declare_keyexpr(format!("lifelong/idle-{i:05}/io")).await.expect("a key"));
    }
    let seconds = started.elapsed().as_secs_f64();
    drop(kept);
    close(session).await;
    seconds
}

async fn close(session: zenoh::Session) {
    let _ = tokio::time::timeout(Duration::from_secs(3), session.close()).await;
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let given: Vec<usize> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .map(|a| a.parse().unwrap_or_else(|_| panic!("{a}: a number of plants")))
        .collect();
    let sizes = if given.is_empty() { vec![1000, 2000, 4000] } else { given };
    println!("plants | adapter's declarations [s] | peer saw every token [s] | as many keys, one session alone [s]");
    for plants in sizes {
        let (declared, sighted) = adapter_declarations(plants).await;
        let alone = keys_alone(plants).await;
        println!("{plants} | {declared:.2} | {sighted:.2} | {alone:.2}");
    }
}
