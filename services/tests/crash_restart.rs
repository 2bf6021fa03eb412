//! The adapter killed with SIGKILL again and again while the simulator publishes: each time it
//! resumes from its checkpoint, the versions a subscriber sees stay continuous, no version is
//! ever published with two different weight vectors, and the checkpoint on disk is always a
//! whole one. And a simulator restarted from seq 0 under a running adapter: followed, not
//! refused.

mod support;

use lifelong::adaptation::AdapterConfig;
use lifelong::messages::{decode, Weights};
use lifelong::model_file::ModelFile;
use lifelong::rng::Rng;
use lifelong::scenario::Scenario;
use lifelong::service::{update_difference, AdapterCore, ServiceCheckpoint, SimCore};
use lifelong::topics::{self, PlantId, Service};
use std::collections::BTreeMap;
use std::time::Duration;
use support::{ep, free_port, shipped, take, wait_token, Proc, Signal};

const SIM: &str = env!("CARGO_BIN_EXE_lifelong-sim");
const ADAPTER: &str = env!("CARGO_BIN_EXE_lifelong-adapter");
const KILLS: usize = 22;

/// A peer session listening on `endpoint` (the adapters connect to it, so each new one is
/// heard at once).
async fn listening_session(endpoint: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("scouting/gossip/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", &serde_json::to_string(&[endpoint]).unwrap()).unwrap();
    c.insert_json5("connect/endpoints", "[]").unwrap();
    zenoh::open(c).await.unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn an_adapter_killed_22_times_keeps_its_versions_continuous_and_unique() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let (sim_ep, test_ep) = (ep(free_port()), ep(free_port()));
    let checkpoints = dir.path().join("checkpoints");
    let checkpoint = checkpoints.join("reactor2.checkpoint.json");
    let settings = dir.path().join("adapter.toml");
    // Short warm-up after each gap, and updates all along.
    std::fs::write(&settings, "[adapter]\nwarmup = 20\nadapt_between_s = [0.0, inf]\n").unwrap();
    let zs = listening_session(&test_ep).await;
    let weights = zs.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    let model = shipped("models/lstm.json").display().to_string();
    let (connect, checkpoint_dir) = (format!("{sim_ep},{test_ep}"), checkpoints.display().to_string());
    let adapter_args = [
        "--config",
        settings.to_str().unwrap(),
        "--model",
        &model,
        "--listen",
        "",
        "--connect",
        &connect,
        "--checkpoint-dir",
        &checkpoint_dir,
    ];
    let mut adapter = Proc::spawn(ADAPTER, &adapter_args, dir.path());
    wait_token(&zs, &topics::liveliness_key(&plant, Service::Adapter), Duration::from_secs(30)).await;
    // 500 samples a second, a window every 20 ms; long enough for every kill.
    let sim_args = ["--listen", &sim_ep, "--speed", "50", "--duration", "2000", "--wait-for", "adapter"];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());

    let mut received: Vec<Weights> = Vec::new();
    let mut rng = Rng::new(2024);
    let drain = |received: &mut Vec<Weights>| {
        while let Ok(Some(sample)) = weights.try_recv() {
            received.push(decode(&sample.payload().to_bytes()).unwrap());
        }
    };
    let mut versions_at_kill = Vec::new();
    for _ in 0..KILLS {
        // Alive for 0.4 to 1 s: some kills land mid-solve, some mid-checkpoint.
        tokio::time::sleep(Duration::from_millis(rng.integer_in(400, 1000))).await;
        assert!(sim.running(), "the run ended before the kills did:\n{}", sim.log());
        adapter.signal(Signal::Kill).await;
        drain(&mut received);
        versions_at_kill.push(received.iter().map(|w| w.version).max().unwrap_or(0));
        // Whatever moment the kill hit, the checkpoint on disk is a whole one.
        if checkpoint.exists() {
            let text = std::fs::read_to_string(&checkpoint).unwrap();
            let whole: Result<ServiceCheckpoint, _> = serde_json::from_str(&text);
            assert!(whole.is_ok(), "a half-written checkpoint: {}", whole.unwrap_err());
        }
        adapter = Proc::spawn(ADAPTER, &adapter_args, dir.path());
    }
    tokio::time::sleep(Duration::from_millis(800)).await;
    adapter.stop().await;
    sim.stop().await;
    drain(&mut received);

    // Updates kept coming between the kills (a life that a loaded machine spends starting up
    // may see none).
    let lives_with_updates = versions_at_kill.windows(2).filter(|v| v[1] > v[0]).count();
    assert!(lives_with_updates >= KILLS / 2, "{versions_at_kill:?}");
    let mut by_version: BTreeMap<u64, &Weights> = BTreeMap::new();
    for w in &received {
        match by_version.get(&w.version) {
            Some(first) => {
                assert_eq!(first.theta, w.theta, "version {} published twice, differently", w.version)
            }
            None => {
                by_version.insert(w.version, w);
            }
        }
    }
    let last = *by_version.keys().last().unwrap();
    let holes: Vec<u64> = (1..=last).filter(|v| !by_version.contains_key(v)).collect();
    assert!(
        holes.is_empty(),
        "versions {holes:?} of 1..={last} never arrived; at the kills: {versions_at_kill:?}"
    );
    assert!(last > 2 * KILLS as u64, "only {last} versions");
    eprintln!(
        "{KILLS} kills: {} updates received, versions 1..={last}, {} published again on resuming",
        received.len(),
        received.len() as u64 - last
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn a_simulator_restarted_from_seq_0_is_followed_without_restarting_the_adapter() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let (sim_ep, test_ep) = (ep(free_port()), ep(free_port()));
    let zs = listening_session(&test_ep).await;
    let weights = zs.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    let model = shipped("models/lstm.json").display().to_string();
    let connect = format!("{sim_ep},{test_ep}");
    let mut adapter =
        Proc::spawn(ADAPTER, &["--model", &model, "--listen", "", "--connect", &connect], dir.path());
    wait_token(&zs, &topics::liveliness_key(&plant, Service::Adapter), Duration::from_secs(30)).await;
    let sim_args = ["--listen", &sim_ep, "--speed", "0", "--duration", "20", "--wait-for", "adapter"];
    for _ in 0..2 {
        let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
        assert!(sim.exit(Duration::from_secs(60)).await.success(), "{}", sim.log());
    }
    let got: Vec<Weights> = take(&weights, 20, Duration::from_secs(60)).await;
    assert!(adapter.running());
    adapter.stop().await;
    // One adapter fed both runs, told apart by their run ids: the window restarts with the
    // second run (its warm-up again), the weights and versions go on.
    let file = ModelFile::from_json(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let mut core = AdapterCore::new(&file, AdapterConfig::default()).unwrap();
    let run = |id| SimCore::new(&Scenario { duration_s: 20.0, ..Scenario::paper() }).with_run(id);
    let want: Vec<Weights> =
        run(1).chain(run(2)).filter_map(|(io, _)| core.handle_sample(&io).unwrap()).collect();
    assert_eq!(want.len(), 20);
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(update_difference(g, w), None, "version {}", w.version);
    }
    assert_eq!(core.counters().restarts, 1);
}
