//! End-to-end tests of the services: the binaries spawned on free loopback ports, talking
//! Zenoh to each other and to a test session.

mod support;

use lifelong::adaptation::AdapterConfig;
use lifelong::messages::{encode, IoSample, Metrics, Weights};
use lifelong::model_file::ModelFile;
use lifelong::recording::Recording;
use lifelong::scenario::Scenario;
use lifelong::service::{update_difference, AdapterCore, SimCore};
use lifelong::topics::{self, PlantId, Service};
use std::path::Path;
use std::process::Command;
use std::time::Duration;
use support::{ep, free_port, latest, session, shipped, take, wait_token, Proc, Signal};
use zenoh::handlers::RingChannel;

const SIM: &str = env!("CARGO_BIN_EXE_lifelong-sim");
const ADAPTER: &str = env!("CARGO_BIN_EXE_lifelong-adapter");
const RECORDER: &str = env!("CARGO_BIN_EXE_lifelong-recorder");
const REPLAY: &str = env!("CARGO_BIN_EXE_lifelong-replay");
const LONG: Duration = Duration::from_secs(60);

fn model_path() -> String {
    shipped("models/lstm.json").display().to_string()
}

/// The paper's scenario run for `seconds`, as `lifelong-sim --duration SECONDS` publishes it.
fn run_of(seconds: f64) -> Vec<IoSample> {
    SimCore::new(&Scenario { duration_s: seconds, ..Scenario::paper() }).map(|(io, _)| io).collect()
}

/// The updates an adapter with default settings gives on `samples`, computed in this process.
fn expected_updates(samples: &[IoSample]) -> Vec<Weights> {
    let file = ModelFile::from_json(&std::fs::read_to_string(model_path()).unwrap()).unwrap();
    let mut core = AdapterCore::new(&file, AdapterConfig::default()).unwrap();
    samples.iter().filter_map(|io| core.handle_sample(io).unwrap()).collect()
}

fn assert_same(got: &[Weights], want: &[Weights]) {
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert_eq!(update_difference(g, w), None, "version {}", w.version);
    }
}

fn adapter_args<'a>(listen: &'a str, connect: &'a str, model: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args =
        vec!["--listen", listen, "--connect", connect, "--model", model, "--metrics-interval", "0.2"];
    args.extend_from_slice(extra);
    args
}

#[tokio::test(flavor = "multi_thread")]
async fn adapter_publishes_answers_counts_bad_samples_and_resumes_after_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let (sim_ep, adapter_ep) = (ep(free_port()), ep(free_port()));
    let checkpoints = dir.path().join("checkpoints").display().to_string();
    let model = model_path();
    let args = adapter_args(&adapter_ep, &sim_ep, &model, &["--checkpoint-dir", &checkpoints]);
    let mut adapter = Proc::spawn(ADAPTER, &args, dir.path());
    let zs = session("peer", &adapter_ep).await;
    let weights = zs.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    let metrics = zs.declare_subscriber(topics::metrics_key(&plant)).with(RingChannel::new(4)).await.unwrap();
    // Seeing the token, this session is connected to the adapter: no update can pass it by.
    wait_token(&zs, &topics::liveliness_key(&plant, Service::Adapter), LONG).await;
    let sim_args = ["--listen", &sim_ep, "--speed", "0", "--duration", "30", "--wait-for", "adapter"];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    let io = zs.declare_publisher(topics::io_key(&plant)).await.unwrap();
    for bad in [
        &b"{\"seq\": 1,"[..],
        br#"{"seq":1,"t":0.1,"u":[1,2,3],"y":[1,2,3,4]}"#,
        br#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,NaN,3,4]}"#,
    ] {
        io.put(bad.to_vec()).await.unwrap();
    }

    assert!(sim.exit(LONG).await.success(), "{}", sim.log());
    // 300 samples: a 100-sample warm-up, then a window every 10.
    let first: Vec<Weights> = take(&weights, 20, LONG).await;
    assert_eq!(first.iter().map(|w| w.version).collect::<Vec<_>>(), (1..=20).collect::<Vec<_>>());
    assert!(first.iter().all(|w| w.theta.len() == 724 && w.theta.iter().all(|v| v.is_finite())));
    assert_eq!(latest(&zs, &plant).await, first[19]);

    // A duplicate and an out-of-order sample, valid otherwise.
    let old = |seq: u64| IoSample {
        seq,
        t: seq as f64 / 10.0,
        u: vec![25.0, 0.6, 0.35, 420.0, 5.0, 0.0],
        y: vec![35.0, 0.55, 0.38, 400.0],
        run: None,
    };
    io.put(encode(&old(299)).unwrap()).await.unwrap();
    io.put(encode(&old(5)).unwrap()).await.unwrap();
    let deadline = tokio::time::Instant::now() + LONG;
    let counted = loop {
        let sample =
            tokio::time::timeout_at(deadline, metrics.recv_async()).await.expect("no metrics").unwrap();
        let m: Metrics = lifelong::messages::decode(&sample.payload().to_bytes()).unwrap();
        if m.rejected.total() == 5 {
            break m;
        }
    };
    let r = counted.rejected;
    assert_eq!((r.malformed, r.dimension, r.non_finite, r.duplicate, r.out_of_order), (1, 1, 1, 1, 1));
    assert_eq!((counted.samples_received, counted.samples_used, counted.version), (305, 300, 20));
    assert!(adapter.running());
    adapter.stop().await;
    assert!(Path::new(&checkpoints).join("reactor2.checkpoint.json").exists());

    // The restarted adapter resumes at version 20 and continues with the next samples.
    let mut adapter = Proc::spawn(ADAPTER, &args, dir.path());
    wait_token(&zs, &topics::liveliness_key(&plant, Service::Adapter), LONG).await;
    assert_eq!(latest(&zs, &plant).await.version, 20);
    let sim_args =
        ["--listen", &sim_ep, "--speed", "0", "--duration", "60", "--start", "30", "--wait-for", "adapter"];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    assert!(sim.exit(LONG).await.success(), "{}", sim.log());
    // The weights in force are published again on resuming, then the next updates.
    let mut second: Vec<Weights> = take(&weights, 31, LONG).await;
    let again = second.iter().position(|w| w.version == 20).expect("version 20 published again");
    assert_eq!(second.remove(again), first[19]);
    assert_eq!(second[0].version, 21);
    // The same updates, bit for bit, as one uninterrupted adapter fed both runs (the second
    // run's excitation is drawn for its 60 s, so it is not the first one continued).
    let all: Vec<Weights> = first.into_iter().chain(second).collect();
    let fed: Vec<IoSample> = run_of(30.0).into_iter().chain(run_of(60.0).into_iter().skip(300)).collect();
    assert_same(&all, &expected_updates(&fed));
    adapter.stop().await;
    zs.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread")]
async fn the_recording_holds_every_sample_and_reproduces_offline() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let (sim_ep, adapter_ep) = (ep(free_port()), ep(free_port()));
    let out = dir.path().join("run.mcap");
    let out_s = out.display().to_string();
    let model = model_path();
    let sim_args =
        ["--listen", &sim_ep, "--speed", "0", "--duration", "30", "--wait-for", "adapter,recorder"];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    let mut adapter = Proc::spawn(ADAPTER, &adapter_args(&adapter_ep, &sim_ep, &model, &[]), dir.path());
    let both = format!("{sim_ep},{adapter_ep}");
    let mut recorder = Proc::spawn(RECORDER, &["--out", &out_s, "--connect", &both], dir.path());
    assert!(sim.exit(LONG).await.success(), "{}", sim.log());
    let zs = session("peer", &adapter_ep).await;
    let deadline = tokio::time::Instant::now() + LONG;
    while latest(&zs, &plant).await.version < 20 {
        assert!(tokio::time::Instant::now() < deadline);
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    recorder.stop().await;
    adapter.stop().await;

    let recording = Recording::from_bytes(&std::fs::read(&out).unwrap()).unwrap();
    let summary = recording.summary();
    assert!(summary.finished);
    let count = |t: String| summary.channels.iter().find(|c| c.topic == t).map_or(0, |c| c.messages);
    assert_eq!(count(topics::io_key(&plant)), 300, "as many io samples as were published");
    assert_eq!(count(topics::truth_key(&plant)), 300);
    assert_eq!(count(topics::weights_key(&plant)), 20);
    assert!(count(topics::metrics_key(&plant)) >= 1);

    let offline = Command::new(support::cli())
        .args(["adapt-offline", "--recording", &out_s, "--model", &model])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&offline.stdout);
    assert!(offline.status.success(), "{text}{}", String::from_utf8_lossy(&offline.stderr));
    assert!(text.contains("20 of 20 recorded versions reproduced bit for bit"), "{text}");
    let inspect = Command::new(support::cli()).args(["inspect", &out_s]).output().unwrap();
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(
        inspect.status.success()
            && text.contains("| lifelong/reactor2/io | lifelong.IoSample (jsonschema) | json | 300 |"),
        "{text}"
    );
    zs.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread")]
async fn replaying_the_reference_recording_through_a_fresh_adapter_gives_its_weights() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let reference = shipped("recordings/reference.mcap");
    let recording = Recording::from_bytes(&std::fs::read(&reference).unwrap()).unwrap();
    let recorded: Vec<Weights> = recording
        .on_topic(&topics::weights_key(&plant))
        .map(|m| lifelong::messages::decode(&m.data).unwrap())
        .collect();
    assert_eq!(recorded.len(), 50);
    let (replay_ep, adapter_ep) = (ep(free_port()), ep(free_port()));
    let model = model_path();
    let reference_s = reference.display().to_string();
    let replay_args = [
        "--listen",
        &replay_ep,
        "--rate",
        "0",
        "--topics",
        "lifelong/*/io",
        "--wait-for",
        "adapter",
        &reference_s,
    ];
    // This adapter gets its whole Zenoh config from a file.
    let zenoh_config = dir.path().join("adapter.json5");
    std::fs::write(
        &zenoh_config,
        format!(
            "{{ mode: 'peer', listen: {{ endpoints: ['{adapter_ep}'] }}, connect: {{ endpoints: ['{replay_ep}'] }},\n  \
             scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }}, timestamping: {{ enabled: true }} }}\n"
        ),
    )
    .unwrap();
    let zenoh_config = zenoh_config.display().to_string();
    // The reference recording was made with the paper's setting.
    let adapter_args = ["--zenoh-config", &zenoh_config, "--model", &model, "--preset", "paper"];
    let mut adapter = Proc::spawn(ADAPTER, &adapter_args, dir.path());
    let zs = session("peer", &adapter_ep).await;
    let weights = zs.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    wait_token(&zs, &topics::liveliness_key(&plant, Service::Adapter), LONG).await;
    let mut replay = Proc::spawn(REPLAY, &replay_args, dir.path());
    assert!(replay.exit(LONG).await.success(), "{}", replay.log());
    let got: Vec<Weights> = take(&weights, 50, LONG).await;
    assert_same(&got, &recorded);
    adapter.stop().await;
    zs.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread")]
async fn router_topology_clients_meet_through_the_simulator_in_router_mode() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let router = ep(free_port());
    let out = dir.path().join("router.mcap").display().to_string();
    let model = model_path();
    let sim_args = [
        "--mode",
        "router",
        "--listen",
        &router,
        "--speed",
        "0",
        "--duration",
        "20",
        "--wait-for",
        "adapter,recorder",
    ];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    // A client needs its router at open.
    sim.wait_listening(&router, LONG);
    let zs = session("client", &router).await;
    let weights = zs.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    let mut adapter =
        Proc::spawn(ADAPTER, &["--mode", "client", "--connect", &router, "--model", &model], dir.path());
    let mut recorder =
        Proc::spawn(RECORDER, &["--mode", "client", "--connect", &router, "--out", &out], dir.path());
    assert!(sim.exit(LONG).await.success(), "{}", sim.log());
    let got: Vec<Weights> = take(&weights, 10, LONG).await;
    assert_same(&got, &expected_updates(&run_of(20.0)));
    tokio::time::sleep(Duration::from_millis(300)).await;
    recorder.stop().await;
    // The router is gone: the clients keep running until they are stopped.
    adapter.stop().await;
    let recording = Recording::from_bytes(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(recording.on_topic(&topics::io_key(&plant)).count(), 200);
    assert_eq!(recording.on_topic(&topics::weights_key(&plant)).count(), 10);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_killed_recorder_leaves_a_recoverable_file() {
    let dir = tempfile::tempdir().unwrap();
    let sim_ep = ep(free_port());
    let out = dir.path().join("killed.mcap");
    let out_s = out.display().to_string();
    let sim_args = ["--listen", &sim_ep, "--speed", "1", "--duration", "20", "--wait-for", "recorder"];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    let mut recorder = Proc::spawn(RECORDER, &["--out", &out_s, "--connect", &sim_ep], dir.path());
    tokio::time::sleep(Duration::from_secs(4)).await;
    recorder.signal(Signal::Kill).await;
    let recording = Recording::from_bytes(&std::fs::read(&out).unwrap()).unwrap();
    let summary = recording.summary();
    assert!(!summary.finished);
    assert!(summary.messages >= 10, "{} messages kept", summary.messages);
    let fixed = dir.path().join("fixed.mcap").display().to_string();
    let status = Command::new(support::cli()).args(["recover", &out_s, "--out", &fixed]).status().unwrap();
    assert!(status.success());
    let fixed = Recording::from_bytes(&std::fs::read(&fixed).unwrap()).unwrap();
    assert!(fixed.summary().finished);
    assert_eq!(fixed.messages(), recording.messages());
    sim.stop().await;
}

#[test]
fn bad_settings_are_refused_before_any_network() {
    let out = Command::new(ADAPTER).args(["--horizon", "0"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("horizon"));
    let out = Command::new(SIM).args(["--speed=-1"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("speed"));
    let out = Command::new(ADAPTER).args(["--plant", "a/b"]).output().unwrap();
    assert!(!out.status.success());
}

#[test]
fn the_reference_recording_is_small_and_reproduces_offline() {
    let reference = shipped("recordings/reference.mcap");
    assert!(std::fs::metadata(&reference).unwrap().len() <= 5 << 20);
    let out = Command::new(support::cli())
        .args([
            "adapt-offline",
            "--recording",
            &reference.display().to_string(),
            "--model",
            &model_path(),
            "--preset",
            "paper",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("50 of 50 recorded versions reproduced bit for bit"), "{text}");
}

#[tokio::test(flavor = "multi_thread")]
async fn recorder_and_replay_read_their_settings_files_and_refuse_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let (sim_ep, recorder_ep, replay_ep) = (ep(free_port()), ep(free_port()), ep(free_port()));
    let out = dir.path().join("io-only.mcap");
    // A list (keys) and strings from the file; the simulator's truth is not among the keys.
    let recorder_toml = dir.path().join("recorder.toml");
    let text = format!(
        "out = {:?}\nkeys = [\"lifelong/*/io\"]\nconnect = {sim_ep:?}\nlisten = {recorder_ep:?}\n",
        out.display().to_string()
    );
    std::fs::write(&recorder_toml, text).unwrap();
    let recorder_toml = recorder_toml.display().to_string();
    let sim_args = ["--listen", &sim_ep, "--speed", "1", "--duration", "2", "--wait-for", "recorder"];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    let mut recorder = Proc::spawn(RECORDER, &["--config", &recorder_toml], dir.path());
    assert!(sim.exit(LONG).await.success(), "{}", sim.log());
    tokio::time::sleep(Duration::from_millis(500)).await;
    recorder.stop().await;
    assert!(recorder.log().contains(&format!("settings from {recorder_toml}")), "{}", recorder.log());
    let summary = Recording::from_bytes(&std::fs::read(&out).unwrap()).unwrap().summary();
    let topics: Vec<(&str, u64)> = summary.channels.iter().map(|c| (c.topic.as_str(), c.messages)).collect();
    assert_eq!(topics, [(topics::io_key(&plant).as_str(), 20)]);

    // The replay: the rate and the topics from the file, the recording on the command line.
    let replay_toml = dir.path().join("replay.toml");
    let text = format!("rate = 0\ntopics = [\"lifelong/*/io\"]\nlisten = {replay_ep:?}\nconnect = \"\"\n");
    std::fs::write(&replay_toml, text).unwrap();
    let replay_toml = replay_toml.display().to_string();
    let out_s = out.display().to_string();
    let mut replay = Proc::spawn(REPLAY, &["--config", &replay_toml, &out_s], dir.path());
    assert!(replay.exit(LONG).await.success(), "{}", replay.log());
    assert!(replay.log().contains(&format!("settings from {replay_toml}")), "{}", replay.log());

    // An unknown setting is named as the flag it would be; a file that is not TOML by its path.
    let unknown = dir.path().join("unknown.toml");
    std::fs::write(&unknown, "out = \"x.mcap\"\nbogus_setting = 3\n").unwrap();
    let broken = dir.path().join("broken.toml");
    std::fs::write(&broken, "rate = = 1\n").unwrap();
    for exe in [RECORDER, REPLAY] {
        let run =
            |file: &Path| Command::new(exe).args(["--config", &file.display().to_string()]).output().unwrap();
        let refused = run(&unknown);
        assert_eq!(refused.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&refused.stderr).contains("--bogus-setting"), "{exe}");
        let refused = run(&broken);
        assert_eq!(refused.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&refused.stderr).contains(&broken.display().to_string()), "{exe}");
    }
}

/// The quadruple tank through the services: the simulator runs it under its own plant id, the
/// adapter serves it with a quadruple-tank model, and the `model` queryable answers the whole
/// model file in force, its weights those of the last update, and with `format=onnx` its ONNX
/// export.
#[tokio::test(flavor = "multi_thread")]
async fn a_quadruple_tank_is_served_and_its_model_in_force_answers_queries() {
    use lifelong::export::onnx::proto::ModelProto;
    use lifelong::export::{export, ExportFormat};
    use lifelong::messages::{decode, ModelInForce};
    use lifelong::models::RecurrentModel;
    use prost::Message;
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::new("tank1").unwrap();
    let (sim_ep, adapter_ep) = (ep(free_port()), ep(free_port()));
    let model = shipped("models/quadtank/lstm.json").display().to_string();
    let args = adapter_args(&adapter_ep, &sim_ep, &model, &["--plant", "tank1"]);
    let mut adapter = Proc::spawn(ADAPTER, &args, dir.path());
    let zs = session("peer", &adapter_ep).await;
    let weights = zs.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    wait_token(&zs, &topics::liveliness_key(&plant, Service::Adapter), LONG).await;
    // 200 samples of 2 s: the 100-sample warm-up, then a window every 10.
    let sim_args = [
        "--listen",
        &sim_ep,
        "--system",
        "quadtank",
        "--plant",
        "tank1",
        "--speed",
        "0",
        "--duration",
        "400",
        "--wait-for",
        "adapter",
    ];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());
    assert!(sim.exit(LONG).await.success(), "{}", sim.log());
    let updates: Vec<Weights> = take(&weights, 10, LONG).await;
    let last = updates.last().unwrap();
    assert_eq!((last.version, last.seq_end, last.t), (10, 199, 398.0));
    let replies = zs.get(topics::model_key(&plant)).timeout(Duration::from_secs(5)).await.unwrap();
    let reply = replies.recv_async().await.expect("an answer on model");
    let in_force: ModelInForce = decode(&reply.result().unwrap().payload().to_bytes()).unwrap();
    assert_eq!((in_force.version, in_force.seq_end, in_force.t), (10, 199, 398.0));
    assert_eq!(in_force.file.signals.output_names(), ["h1", "h2"]);
    assert_eq!(in_force.file.signals.tau, 2.0);
    assert_eq!(in_force.file.model.params(), &last.theta[..]);
    // The same model as ONNX: the export of the file in force, its version in the metadata.
    let onnx_key = format!("{}?format=onnx", topics::model_key(&plant));
    let replies = zs.get(&onnx_key).timeout(Duration::from_secs(5)).await.unwrap();
    let reply = replies.recv_async().await.expect("an answer on model?format=onnx");
    let bytes = reply.result().unwrap().payload().to_bytes().into_owned();
    assert_eq!(bytes, export(&in_force.file, ExportFormat::Onnx, false, 10).unwrap());
    let onnx = ModelProto::decode(bytes.as_slice()).unwrap();
    let version = onnx.metadata_props.iter().find(|e| e.key == "weights_version").unwrap();
    assert_eq!(version.value, "10");
    assert_eq!(onnx.graph.unwrap().output[1].name, "y");
    // A format the adapter does not know is an error reply that names it.
    let bad_key = format!("{}?format=tflite", topics::model_key(&plant));
    let replies = zs.get(&bad_key).timeout(Duration::from_secs(5)).await.unwrap();
    let reply = replies.recv_async().await.expect("an answer on model?format=tflite");
    let refusal = reply
        .result()
        .expect_err("an unknown format is refused")
        .payload()
        .try_to_string()
        .unwrap()
        .into_owned();
    assert!(refusal.contains("unknown export format 'tflite'"), "{refusal}");
    adapter.stop().await;
}
