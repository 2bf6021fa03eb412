//! The closed loop over Zenoh: `lifelong-sim --control external` and `lifelong-mpc` as
//! processes, the test playing the adapter (it answers `weights/latest` and publishes weight
//! updates) and a faulty peer (bad weights to the controller, bad commands to the simulator).
//! Bad messages are refused and counted; a controller killed with SIGKILL leaves the plant
//! holding its last command, and a restarted one resumes from the latest weights. And
//! `lifelong demo --closed-loop`, its four processes: every command recorded with its version.

mod support;

use lifelong::messages::{decode, encode, ControllerMetrics, IoSample, LoopMetrics, PlantCommand, Weights};
use lifelong::model_file::ModelFile;
use lifelong::models::RecurrentModel;
use lifelong::topics::{self, PlantId, Service};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use support::{ep, free_port, shipped, wait_token, Proc, Signal};
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::Sample;

const SIM: &str = env!("CARGO_BIN_EXE_lifelong-sim");
const MPC: &str = env!("CARGO_BIN_EXE_lifelong-mpc");
/// Longest wait for anything the test expects.
const WAIT: Duration = Duration::from_secs(30);
/// Reactor 2's manipulated inputs in its io vector: F20 and Q2.
const F20: usize = 4;
const Q2: usize = 5;

/// A peer listening on `listen` and connecting to `connect` (retried until the simulator is up).
async fn peer(listen: &str, connect: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("scouting/gossip/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", &serde_json::to_string(&[listen]).unwrap()).unwrap();
    c.insert_json5("connect/endpoints", &serde_json::to_string(&[connect]).unwrap()).unwrap();
    zenoh::open(c).await.unwrap()
}

fn weights(version: u64, theta: Vec<f64>, accepted: bool) -> Weights {
    Weights {
        version,
        seq_end: 0,
        t: 0.0,
        model: "lstm".into(),
        theta,
        cost_before: None,
        cost_after: None,
        iterations: 1,
        termination: None,
        solve_ms: 0.1,
        accepted,
        guarded: false,
        candidate: None,
    }
}

/// The next message on `sub` that decodes and passes `keep`.
async fn next<M: lifelong::messages::Message>(
    sub: &zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    what: &str,
    keep: impl Fn(&M) -> bool,
) -> M {
    let deadline = tokio::time::Instant::now() + WAIT;
    loop {
        let sample = tokio::time::timeout_at(deadline, sub.recv_async())
            .await
            .unwrap_or_else(|_| panic!("no {what} after {WAIT:?}"))
            .unwrap();
        // The test's own bad messages come back to it too: those do not decode.
        if let Ok(m) = decode::<M>(&sample.payload().to_bytes()) {
            if keep(&m) {
                return m;
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn a_killed_controller_leaves_the_plant_holding_and_a_restarted_one_resumes_from_the_latest_weights() {
    let dir = tempfile::tempdir().unwrap();
    let plant = PlantId::default();
    let (sim_ep, test_ep) = (ep(free_port()), ep(free_port()));
    let file = ModelFile::from_json(&std::fs::read_to_string(shipped("models/lstm.json")).unwrap()).unwrap();
    let theta = file.model.params().to_vec();
    let scaled = |f: f64| theta.iter().map(|v| v * f).collect::<Vec<f64>>();

    // The test is the adapter: weights/latest answers version 5.
    let zs = peer(&test_ep, &sim_ep).await;
    let latest = Arc::new(Mutex::new(encode(&weights(5, scaled(1.0001), true)).unwrap()));
    let answer = Arc::clone(&latest);
    let _queryable = zs
        .declare_queryable(topics::weights_latest_key(&plant))
        .callback(move |query| {
            let bytes = answer.lock().unwrap().clone();
            let key = query.key_expr().clone();
            tokio::spawn(async move {
                let _ = query.reply(key, bytes).await;
            });
        })
        .await
        .unwrap();
    let commands = zs.declare_subscriber(topics::command_key(&plant)).await.unwrap();
    let io = zs.declare_subscriber(topics::io_key(&plant)).await.unwrap();
    let loop_metrics = zs.declare_subscriber(topics::loop_metrics_key(&plant)).await.unwrap();
    let mpc_metrics = zs.declare_subscriber(topics::controller_metrics_key(&plant)).await.unwrap();
    // The simulator waits for this token too, so the test hears its first sample.
    let _token =
        zs.liveliness().declare_token(topics::liveliness_key(&plant, Service::Recorder)).await.unwrap();

    let scenario = shipped("scenarios/control/reactor2.toml").display().to_string();
    let model = shipped("models/lstm.json").display().to_string();
    let connect = format!("{sim_ep},{test_ep}");
    let mpc_args = [
        "--model",
        &model,
        "--scenario",
        &scenario,
        "--listen",
        "",
        "--connect",
        &connect,
        "--metrics-interval",
        "0.2",
    ];
    let mut mpc = Proc::spawn(MPC, &mpc_args, dir.path());
    wait_token(&zs, &topics::liveliness_key(&plant, Service::Mpc), WAIT).await;
    let sim_args = [
        "--control",
        "external",
        "--scenario",
        &scenario,
        "--listen",
        &sim_ep,
        "--speed",
        "10",
        "--command-timeout",
        "0.3",
        "--metrics-interval",
        "0.2",
        "--wait-for",
        "mpc,recorder",
    ];
    let mut sim = Proc::spawn(SIM, &sim_args, dir.path());

    // The controller started from weights/latest: its first command says version 5.
    let first: PlantCommand = next(&commands, "command", |_| true).await;
    assert_eq!(first.version, 5, "{first:?}");
    assert_eq!(first.inputs.keys().collect::<Vec<_>>(), ["F20", "Q2"]);

    // Bad weights are refused and counted; a good version 7 is taken.
    for bad in [
        encode(&weights(6, theta[1..].to_vec(), true)).unwrap(),
        String::from_utf8(encode(&weights(6, scaled(1.0), true)).unwrap())
            .unwrap()
            .replacen("\"theta\":[", "\"theta\":[NaN,", 1)
            .into_bytes(),
        encode(&weights(4, scaled(1.0002), true)).unwrap(),
        encode(&weights(6, scaled(1.0002), false)).unwrap(),
    ] {
        zs.put(topics::weights_key(&plant), bad).await.unwrap();
    }
    let seven = encode(&weights(7, scaled(1.0003), true)).unwrap();
    *latest.lock().unwrap() = seven.clone();
    zs.put(topics::weights_key(&plant), seven).await.unwrap();
    let taken: PlantCommand =
        next(&commands, "command of version 7", |c: &PlantCommand| c.version == 7).await;
    let m: ControllerMetrics = next(&mpc_metrics, "controller metrics", |m: &ControllerMetrics| {
        m.last_seq.is_some_and(|s| s >= taken.seq)
    })
    .await;
    let w = m.weights_refused;
    assert_eq!((w.dimension, w.non_finite, w.old, w.not_accepted), (1, 1, 1, 1), "{m:?}");
    assert_eq!((m.version, m.versions_taken), (7, 2));
    // command/latest answers the last command.
    let replies = zs.get(topics::command_latest_key(&plant)).timeout(Duration::from_secs(3)).await.unwrap();
    let reply = replies.recv_async().await.unwrap();
    let answered: PlantCommand = decode(&reply.result().unwrap().payload().to_bytes()).unwrap();
    assert_eq!(answered.version, 7);

    // Bad commands to the simulator are refused and counted.
    let good = encode(&taken).unwrap();
    let text = String::from_utf8(good.clone()).unwrap();
    for bad in [
        text.replacen("\"Q2\":", "\"Q3\":", 1).into_bytes(),
        text.replacen("\"F20\":", "\"F20\":NaN,\"x\":", 1).into_bytes(),
        encode(&PlantCommand { run: Some(1), ..taken.clone() }).unwrap(),
        encode(&PlantCommand { seq: 0, ..taken.clone() }).unwrap(),
    ] {
        zs.put(topics::command_key(&plant), bad).await.unwrap();
    }
    let refused: LoopMetrics = next(&loop_metrics, "loop metrics with the refusals", |m: &LoopMetrics| {
        m.commands_refused.dimension >= 1 && m.commands_refused.other_run >= 1 && m.commands_late >= 1
    })
    .await;
    assert_eq!(refused.commands_refused.non_finite + refused.commands_refused.malformed, 1, "{refused:?}");

    // SIGKILL: the plant holds the last command it got.
    mpc.signal(Signal::Kill).await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    // The controller's last command: of the plant's run (the test's own bad ones are not),
    // the highest seq.
    let mut last = taken.clone();
    while let Ok(Some(sample)) = commands.try_recv() {
        if let Ok(c) = decode::<PlantCommand>(&sample.payload().to_bytes()) {
            if c.run == taken.run && c.seq > last.seq {
                last = c;
            }
        }
    }
    let held: Vec<IoSample> = {
        let mut held = Vec::new();
        while held.len() < 4 {
            let s: IoSample = next(&io, "io sample after the kill", |s: &IoSample| s.seq > last.seq).await;
            held.push(s);
        }
        held
    };
    for s in &held {
        assert_eq!((s.u[F20], s.u[Q2]), (last.inputs["F20"], last.inputs["Q2"]), "seq {}", s.seq);
    }
    let missing: LoopMetrics =
        next(&loop_metrics, "loop metrics with missing commands", |m: &LoopMetrics| m.commands_missing >= 3)
            .await;
    assert!(sim.running(), "the simulator stopped without its controller:\n{}", sim.log());

    // Restarted, the controller resumes from the latest weights, version 7.
    let mut mpc = Proc::spawn(MPC, &mpc_args, dir.path());
    let resumed: PlantCommand = next(&commands, "command after the restart", |c: &PlantCommand| {
        c.run == last.run && c.seq > last.seq
    })
    .await;
    assert_eq!(resumed.version, 7, "{resumed:?}");
    let applied: IoSample =
        next(&io, "io sample after the restart", |s: &IoSample| s.seq == resumed.seq + 1).await;
    assert_eq!((applied.u[F20], applied.u[Q2]), (resumed.inputs["F20"], resumed.inputs["Q2"]));
    mpc.stop().await;
    sim.stop().await;
    eprintln!(
        "held {} samples at F20 = {}, Q2 = {}; {} counted missing by then; resumed at seq {}",
        held.len(),
        last.inputs["F20"],
        last.inputs["Q2"],
        missing.commands_missing,
        resumed.seq
    );
}

#[test]
fn the_closed_loop_demo_records_every_command_with_the_version_that_made_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("loop.mcap");
    // 120 s: the adapter updates from 100 s on; with the paper's setting every update goes
    // into force (the default's probation keeps the first ones out).
    let run = std::process::Command::new(support::cli())
        .args([
            "demo",
            "--closed-loop",
            "--duration",
            "120",
            "--preset",
            "paper",
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(support::repo())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("| before drift xA2 | T2 | avg |"), "{stdout}");
    assert!(stdout.contains("mpc over zenoh | adapted (paper) | yes |"), "{stdout}");
    let recording = lifelong::recording::Recording::from_bytes(&std::fs::read(&out).unwrap()).unwrap();
    let plant = PlantId::default();
    let io: Vec<IoSample> =
        recording.on_topic(&topics::io_key(&plant)).map(|m| decode(&m.data).unwrap()).collect();
    let commands: Vec<PlantCommand> =
        recording.on_topic(&topics::command_key(&plant)).map(|m| decode(&m.data).unwrap()).collect();
    let weights: Vec<Weights> =
        recording.on_topic(&topics::weights_key(&plant)).map(|m| decode(&m.data).unwrap()).collect();
    assert_eq!(io.len(), 1200);
    let answered: Vec<u64> = commands.iter().map(|c| c.seq).collect();
    assert_eq!(answered, (0..1200).collect::<Vec<u64>>(), "one command per sample, in order");
    // Every command names a version the adapter put in force (or the model file's), and the
    // adapter's updates reached the controller.
    let in_force: Vec<u64> = weights.iter().filter(|w| w.accepted).map(|w| w.version).collect();
    assert!(commands.iter().all(|c| c.version == 0 || in_force.contains(&c.version)));
    assert!(commands.iter().any(|c| c.version > 0), "no command used adapted weights");
    // Each sample's manipulated inputs are the command that answered the one before.
    for (c, s) in commands.iter().zip(io.iter().skip(1)) {
        assert_eq!((s.u[F20], s.u[Q2]), (c.inputs["F20"], c.inputs["Q2"]), "seq {}", s.seq);
    }
    assert!(stdout.contains("recorded versions reproduced bit for bit ("), "{stdout}");
}
