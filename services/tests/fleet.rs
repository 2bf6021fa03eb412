//! A fleet through a router: one simulator process publishing twelve plants, two adapter
//! processes sharing them by disjoint patterns, a recorder as the router, everything else its
//! client; every plant gets exactly the updates its own adapter would give, from the adapter
//! whose pattern it matches.

mod support;

use lifelong::adaptation::AdapterConfig;
use lifelong::messages::{decode, FleetStatus, Weights};
use lifelong::model_file::ModelFile;
use lifelong::recording::Recording;
use lifelong::scenario::Scenario;
use lifelong::service::{update_difference, AdapterCore, SimCore};
use lifelong::topics::{self, fleet_member, PlantId, Service, Topic};
use std::collections::BTreeMap;
use std::time::Duration;
use support::{ep, free_port, session, shipped, wait_token, Proc};

const SIM: &str = env!("CARGO_BIN_EXE_lifelong-sim");
const ADAPTER: &str = env!("CARGO_BIN_EXE_lifelong-adapter");
const RECORDER: &str = env!("CARGO_BIN_EXE_lifelong-recorder");
const LONG: Duration = Duration::from_secs(90);
const PLANTS: usize = 12;
const SPREAD: f64 = 0.3;
const SECONDS: f64 = 15.0;

/// What plant `i` of `lifelong-sim --plants M --drift-spread SPREAD --duration SECONDS` gets
/// from an adapter with default settings, computed in this process.
fn expected_updates(i: usize) -> Vec<Weights> {
    let model = shipped("models/lstm.json");
    let file = ModelFile::from_json(&std::fs::read_to_string(model).unwrap()).unwrap();
    let mut core = AdapterCore::new(&file, AdapterConfig::default()).unwrap();
    let scenario = Scenario { duration_s: SECONDS, ..Scenario::paper() }.fleet_member(i as u64, SPREAD);
    SimCore::new(&scenario).filter_map(|(io, _)| core.handle_sample(&io).unwrap()).collect()
}

#[tokio::test(flavor = "multi_thread")]
async fn two_adapters_share_a_fleet_through_a_router_and_every_plant_gets_its_updates() {
    let dir = tempfile::tempdir().unwrap();
    let router = ep(free_port());
    let out = dir.path().join("fleet.mcap").display().to_string();
    let recorder_args = ["--mode", "router", "--listen", &router, "--connect", "", "--out", &out];
    let mut recorder = Proc::spawn(RECORDER, &recorder_args, dir.path());
    // A client needs its router at open.
    recorder.wait_listening(&router, LONG);
    let zs = session("client", &router).await;
    let weights = zs.declare_subscriber("lifelong/*/weights").await.unwrap();
    let status = zs.declare_subscriber("lifelong/*/fleet").await.unwrap();
    let model = shipped("models/lstm.json").display().to_string();
    let adapter = |pattern: &str, name: &str| {
        let args = [
            "--mode",
            "client",
            "--connect",
            &router,
            "--model",
            &model,
            "--plants",
            pattern,
            "--name",
            name,
            "--workers",
            "2",
            "--metrics-interval",
            "0.2",
        ];
        Proc::spawn(ADAPTER, &args, dir.path())
    };
    // reactor2-0000 ... reactor2-0009, and reactor2-0010, reactor2-0011.
    let mut first = adapter("reactor2-000*", "first-ten");
    let mut rest = adapter("reactor2-001*", "last-two");
    let (plants, spread, seconds) = (PLANTS.to_string(), SPREAD.to_string(), SECONDS.to_string());
    let sim_args = [
        "--mode",
        "client",
        "--connect",
        &router,
        "--plants",
        &plants,
        "--drift-spread",
        &spread,
        "--speed",
        "0",
        "--duration",
        &seconds,
        "--truth-every",
        "10",
        "--wait-for",
        "adapter",
    ];
    // The recorder is recording once its token is up.
    wait_token(&zs, &topics::liveliness_key(&PlantId::default(), Service::Recorder), LONG).await;
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    assert!(sim.exit(LONG).await.success(), "{}", sim.log());

    let expected: BTreeMap<PlantId, Vec<Weights>> =
        (0..PLANTS).map(|i| (fleet_member(&PlantId::default(), i).unwrap(), expected_updates(i))).collect();
    let total: usize = expected.values().map(Vec::len).sum();
    assert!(expected.values().all(|w| w.len() == 5), "a 15 s run gives 5 updates a plant");
    let mut got: BTreeMap<PlantId, Vec<Weights>> = BTreeMap::new();
    let deadline = tokio::time::Instant::now() + LONG;
    while got.values().map(Vec::len).sum::<usize>() < total {
        let sample =
            tokio::time::timeout_at(deadline, weights.recv_async()).await.expect("updates missing").unwrap();
        let Some((plant, Topic::Weights)) = Topic::parse(sample.key_expr().as_str()) else { panic!() };
        got.entry(plant).or_default().push(decode(&sample.payload().to_bytes()).unwrap());
    }
    for (plant, want) in &expected {
        let have = &got[plant];
        assert_eq!(have.len(), want.len(), "{plant}");
        for (h, w) in have.iter().zip(want) {
            assert_eq!(update_difference(h, w), None, "{plant} version {}", w.version);
        }
    }
    // The plants drift apart: the weights they were last solved for differ (probation's line,
    // published as the candidate while it holds it out of force).
    let last = |i: usize| {
        let update = got[&fleet_member(&PlantId::default(), i).unwrap()].last().unwrap();
        update.candidate.clone().unwrap_or_else(|| update.theta.clone())
    };
    assert_ne!(last(0), last(11));

    // Each adapter reports the plants it serves and a latency for every window. The statuses
    // queued since the start come first, and a window counts as solved before its update is
    // published and its latency recorded (the first updates wait for their subscribers): the
    // status to read is the one that counts every update published.
    let mut seen: BTreeMap<String, FleetStatus> = BTreeMap::new();
    while seen.values().map(|s| s.weights_published).sum::<u64>() < total as u64 {
        let sample =
            tokio::time::timeout_at(deadline, status.recv_async()).await.expect("no status").unwrap();
        let s: FleetStatus = decode(&sample.payload().to_bytes()).unwrap();
        seen.insert(s.adapter.clone(), s);
    }
    assert_eq!((seen["first-ten"].plants, seen["first-ten"].windows_solved), (10, 50));
    assert_eq!((seen["last-two"].plants, seen["last-two"].windows_solved), (2, 10));
    assert!(seen.values().all(|s| s.window_latency_ms_p99.is_some_and(|l| l >= 0.0)));

    first.stop().await;
    rest.stop().await;
    recorder.stop().await;
    let recording = Recording::from_bytes(&std::fs::read(&out).unwrap()).unwrap();
    for plant in expected.keys() {
        assert_eq!(recording.on_topic(&topics::io_key(plant)).count(), 150, "{plant}");
    }
}
