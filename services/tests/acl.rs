//! Zenoh access control with the shipped configs (services/acl/): a router enforcing the ACL,
//! the real adapter logged in as `adapter`, the real simulator as `sim`, and an intruder that
//! logs in with valid credentials of another user and publishes weights, answers the latest
//! weights query and claims the adapter's liveliness. A subscriber receives the adapter's
//! weights and never the intruder's; clients with no or wrong credentials are not let in. The
//! controller's commands, likewise, come from the user `mpc` alone.

mod support;

use lifelong::messages::{decode, encode, Weights};
use lifelong::topics::{self, PlantId, Service};
use std::path::{Path, PathBuf};
use std::time::Duration;
use support::{free_port, shipped, wait_token, Proc};

const ADAPTER: &str = env!("CARGO_BIN_EXE_lifelong-adapter");
const SIM: &str = env!("CARGO_BIN_EXE_lifelong-sim");
const RECORDER: &str = env!("CARGO_BIN_EXE_lifelong-recorder");
const LONG: Duration = Duration::from_secs(60);
/// The intruder's weights carry this version, which the adapter never reaches in the test.
const FORGED_VERSION: u64 = 999_999;

/// A shipped config with the port and the credentials file made the test's.
fn config_text(name: &str, port: u16) -> String {
    let text = std::fs::read_to_string(shipped(&format!("services/acl/{name}.json5"))).unwrap();
    assert!(text.contains("tcp/127.0.0.1:7447"), "{name}: no loopback endpoint");
    let credentials = shipped("services/acl/credentials.txt").display().to_string();
    text.replace("tcp/127.0.0.1:7447", &format!("tcp/127.0.0.1:{port}"))
        .replace("\"services/acl/credentials.txt\"", &format!("{credentials:?}"))
}

fn config_file(name: &str, port: u16, dir: &Path) -> PathBuf {
    let path = dir.join(format!("{name}.json5"));
    std::fs::write(&path, config_text(name, port)).unwrap();
    path
}

/// A session of `user`'s shipped client config, with `password` instead of the shipped one
/// (`None`: no credentials at all).
async fn open_as(
    user: &str,
    password: Option<&str>,
    port: u16,
    _dir: &Path,
) -> zenoh::Result<zenoh::Session> {
    let mut text = config_text(user, port);
    match password {
        Some(p) => text = text.replace(&format!("example-{user}-password"), p),
        None => {
            text = text.replace(
                &format!("usrpwd: {{ user: \"{user}\", password: \"example-{user}-password\" }}"),
                "usrpwd: {}",
            )
        }
    }
    zenoh::open(zenoh::Config::from_json5(&text).unwrap()).await
}

/// Opens `user`'s session once the router listens.
async fn open_when_up(user: &str, port: u16, dir: &Path) -> zenoh::Session {
    let deadline = tokio::time::Instant::now() + LONG;
    loop {
        match open_as(user, Some(&format!("example-{user}-password")), port, dir).await {
            Ok(s) => return s,
            Err(e) => assert!(tokio::time::Instant::now() < deadline, "router not up: {e}"),
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

fn forged(version: u64) -> Vec<u8> {
    let w = Weights {
        version,
        seq_end: 1,
        t: 0.1,
        model: "lstm".into(),
        theta: vec![7.0; 724],
        cost_before: None,
        cost_after: None,
        iterations: 0,
        termination: None,
        solve_ms: 0.0,
        accepted: true,
        guarded: false,
        candidate: None,
    };
    encode(&w).unwrap()
}

/// The access-controlled router (a recorder with `router.json5`) on a free port, and the port.
fn router(dir: &Path) -> (u16, Proc) {
    let port = free_port();
    let config = config_file("router", port, dir).display().to_string();
    let out = dir.join("router.mcap").display().to_string();
    (port, Proc::spawn(RECORDER, &["--zenoh-config", &config, "--out", &out], dir))
}

#[tokio::test(flavor = "multi_thread")]
async fn only_the_adapter_publishes_weights() {
    let dir = tempfile::tempdir().unwrap();
    let (port, _router) = router(dir.path());
    let plant = PlantId::default();
    let viewer = open_when_up("viewer", port, dir.path()).await;

    // No credentials, or a wrong password: not let in at all.
    assert!(open_as("viewer", None, port, dir.path()).await.is_err(), "a client without credentials got in");
    assert!(open_as("sim", Some("guess"), port, dir.path()).await.is_err(), "a wrong password got in");

    let weights = viewer.declare_subscriber(topics::weights_key(&plant)).await.unwrap();
    let intruder = open_when_up("sim", port, dir.path()).await;
    assert_eq!(intruder.info().routers_zid().await.count(), 1, "the intruder is connected");
    let latest_key = topics::weights_latest_key(&plant);
    let _fake_latest = intruder
        .declare_queryable(&latest_key)
        .callback({
            let key = latest_key.clone();
            move |q| {
                let _ = zenoh::Wait::wait(q.reply(&key, forged(FORGED_VERSION)));
            }
        })
        .await
        .unwrap();
    let _fake_token =
        intruder.liveliness().declare_token(topics::liveliness_key(&plant, Service::Adapter)).await.unwrap();
    // Allowed for `sim`: its samples reach the adapter (the test would see no update otherwise).
    let forger = intruder.declare_publisher(topics::weights_key(&plant)).await.unwrap();

    // The claimed token must not make the adapter look alive before it is. The intruder's own
    // token, declared after it and allowed, shows when it would have arrived.
    let _own_token =
        intruder.liveliness().declare_token(topics::liveliness_key(&plant, Service::Sim)).await.unwrap();
    wait_token(&viewer, &topics::liveliness_key(&plant, Service::Sim), LONG).await;
    let replies = viewer
        .liveliness()
        .get(topics::liveliness_key(&plant, Service::Adapter))
        .timeout(Duration::from_millis(500))
        .await
        .unwrap();
    let mut alive = 0;
    while let Ok(reply) = replies.recv_async().await {
        alive += usize::from(reply.result().is_ok());
    }
    assert_eq!(alive, 0, "the intruder's liveliness token went through");

    let adapter_config = config_file("adapter", port, dir.path()).display().to_string();
    let model = shipped("models/lstm.json").display().to_string();
    let mut adapter = Proc::spawn(
        ADAPTER,
        &["--zenoh-config", &adapter_config, "--model", &model, "--metrics-interval", "0.2"],
        dir.path(),
    );
    wait_token(&viewer, &topics::liveliness_key(&plant, Service::Adapter), LONG).await;
    let sim_config = config_file("sim", port, dir.path()).display().to_string();
    let mut sim = Proc::spawn(
        SIM,
        &["--zenoh-config", &sim_config, "--speed", "0", "--duration", "20", "--wait-for", "adapter"],
        dir.path(),
    );
    let mut forged_sent = 0u64;
    while sim.running() {
        forger.put(forged(FORGED_VERSION + forged_sent)).await.unwrap();
        forged_sent += 1;
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert!(sim.exit(LONG).await.success(), "{}", sim.log());
    // 200 samples: a 100-sample warm-up, then a window every 10.
    let mut got = Vec::new();
    let deadline = tokio::time::Instant::now() + LONG;
    while got.len() < 10 {
        let sample = tokio::time::timeout_at(deadline, weights.recv_async()).await.expect("updates").unwrap();
        got.push(decode::<Weights>(&sample.payload().to_bytes()).unwrap());
    }
    for _ in 0..5 {
        forger.put(forged(FORGED_VERSION)).await.unwrap();
        forged_sent += 1;
    }
    // Anything else that arrives within a second is checked too.
    while let Ok(Ok(sample)) = tokio::time::timeout(Duration::from_secs(1), weights.recv_async()).await {
        got.push(decode::<Weights>(&sample.payload().to_bytes()).unwrap());
    }
    assert!(forged_sent > 5);
    assert_eq!(
        got.iter().map(|w| w.version).collect::<Vec<_>>(),
        (1..=10).collect::<Vec<_>>(),
        "forged weights got in"
    );
    assert!(got.iter().all(|w| w.theta.len() == 724 && w.theta[0] != 7.0));

    // The latest weights come from the adapter alone.
    let replies = viewer.get(&latest_key).timeout(Duration::from_secs(2)).await.unwrap();
    let mut answers = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            answers.push(decode::<Weights>(&sample.payload().to_bytes()).unwrap().version);
        }
    }
    assert_eq!(answers, vec![10], "answers to weights/latest");
    adapter.stop().await;
    eprintln!("acl: {forged_sent} forged weights refused, 10 updates of the adapter received");
}

/// A closed loop's simulator takes its inputs from `lifelong/<plant>/command`: only the user
/// `mpc` may put there or answer `command/latest`. Another user's commands (here the adapter's,
/// and the simulator's own) reach no subscriber; the controller's do.
#[tokio::test(flavor = "multi_thread")]
async fn only_the_controller_publishes_commands() {
    let dir = tempfile::tempdir().unwrap();
    let (port, _router) = router(dir.path());
    let plant = PlantId::default();
    let sim = open_when_up("sim", port, dir.path()).await;
    let commands = sim.declare_subscriber(topics::command_key(&plant)).await.unwrap();
    let intruders =
        [open_when_up("adapter", port, dir.path()).await, open_when_up("sim", port, dir.path()).await];
    let mpc = open_when_up("mpc", port, dir.path()).await;
    // The subscriber's own token, once seen by the controller, shows the routes are up.
    let _token = sim.liveliness().declare_token(topics::liveliness_key(&plant, Service::Sim)).await.unwrap();
    wait_token(&mpc, &topics::liveliness_key(&plant, Service::Sim), LONG).await;
    let key = topics::command_key(&plant);
    for round in 0..20u8 {
        for intruder in &intruders {
            intruder.put(&key, vec![b'x', round]).await.unwrap();
        }
        mpc.put(&key, vec![b'm', round]).await.unwrap();
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut got = Vec::new();
    let deadline = tokio::time::Instant::now() + LONG;
    while got.len() < 20 {
        let sample =
            tokio::time::timeout_at(deadline, commands.recv_async()).await.expect("commands").unwrap();
        got.push(sample.payload().to_bytes().to_vec());
    }
    while let Ok(Ok(sample)) = tokio::time::timeout(Duration::from_secs(1), commands.recv_async()).await {
        got.push(sample.payload().to_bytes().to_vec());
    }
    let from_mpc: Vec<Vec<u8>> = (0..20u8).map(|r| vec![b'm', r]).collect();
    assert_eq!(got, from_mpc, "only the controller's commands arrive, each once, in order");
}

/// Every shipped config parses, meets only explicit loopback endpoints and scouts nothing.
#[test]
fn the_shipped_configs_are_loopback_only() {
    let mut n = 0;
    for entry in std::fs::read_dir(shipped("services/acl")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json5") {
            continue;
        }
        let config = zenoh::Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for key in ["scouting/multicast/enabled", "scouting/gossip/enabled"] {
            assert_eq!(config.get_json(key).unwrap(), "false", "{}: {key}", path.display());
        }
        for key in ["listen/endpoints", "connect/endpoints"] {
            let endpoints: Vec<String> = serde_json::from_str(&config.get_json(key).unwrap()).unwrap();
            assert!(
                endpoints.iter().all(|e| e.starts_with("tcp/127.0.0.1:")),
                "{}: {key} = {endpoints:?}",
                path.display()
            );
        }
        n += 1;
    }
    assert_eq!(n, 7, "router and six clients");
}
