//! The Python example (`examples/python/`) with the services: a plant that is not written in
//! Rust, recorded, imported, trained on and adapted to, and a Python subscriber that follows the
//! adapter's weights with its own numpy forward pass, which must agree with lifelong's.
//!
//! They need a Python with the example's pinned packages, which `cargo test` alone does not make,
//! so they are ignored there, with that reason; `.ci/run`, the project's test command, makes the
//! venv and runs them with `--include-ignored`. The Python is `LIFELONG_PYTHON` (any venv with
//! `examples/python/requirements.txt`), else `.ci/venv/bin/python`; a run that asks for these
//! tests without either fails, saying so, rather than passing without running them.

mod support;

use services_common::supervisor::{Logs, Supervised};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Output};
use std::time::Duration;
use support::{ep, free_port, shipped, Proc};

const ADAPTER: &str = env!("CARGO_BIN_EXE_lifelong-adapter");
const RECORDER: &str = env!("CARGO_BIN_EXE_lifelong-recorder");
const LONG: Duration = Duration::from_secs(60);
/// Relative agreement asked of the numpy and Rust error measures.
const AGREEMENT: f64 = 1e-9;

/// The Python to run the example with; a missing one fails the test, saying how to make it.
fn python() -> PathBuf {
    match std::env::var_os("LIFELONG_PYTHON").filter(|v| !v.is_empty()) {
        Some(p) => {
            let p = PathBuf::from(p);
            assert!(p.exists(), "LIFELONG_PYTHON={} does not exist", p.display());
            p
        }
        None => {
            let venv = shipped(".ci/venv/bin/python");
            assert!(
                venv.exists(),
                "no Python for examples/python: run .ci/run, which makes .ci/venv with the pinned \
                 packages, or set LIFELONG_PYTHON to a python with examples/python/requirements.txt"
            );
            venv
        }
    }
}

fn script(name: &str) -> String {
    shipped("examples/python").join(name).display().to_string()
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// A Python script run as a process, its stdout and stderr in files; killed on drop.
struct Script {
    name: String,
    child: Supervised,
}

/// How often a script's stdout is read while it is waited for.
const PRINT_POLL: Duration = Duration::from_millis(50);

impl Script {
    fn spawn(python: &Path, name: &str, args: &[&str], dir: &Path) -> Script {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let logs = Logs::stderr(dir.join(format!("{name}-{n}.err")))
            .with_stdout(dir.join(format!("{name}-{n}.out")));
        let mut command = Command::new(python);
        command.arg(script(name)).args(args).current_dir(support::repo()).env("PYTHONUNBUFFERED", "1");
        Script { name: name.to_string(), child: Supervised::spawn(name, command, logs).unwrap() }
    }

    fn stdout(&self) -> String {
        self.child.stdout()
    }

    fn logs(&self) -> String {
        let err = self.child.log();
        format!("--- {} stdout ---\n{}--- {} stderr ---\n{err}", self.name, self.stdout(), self.name)
    }

    /// Waits for the process to exit by itself.
    async fn exit(&mut self, timeout: Duration) -> ExitStatus {
        let exited = tokio::task::block_in_place(|| self.child.wait(timeout));
        exited.unwrap_or_else(|_| panic!("{} did not exit in {timeout:?}\n{}", self.name, self.logs()))
    }

    /// Waits until its stdout holds `text`.
    async fn printed(&mut self, text: &str, timeout: Duration) {
        let what = format!("print '{text}'");
        let printed = |c: &Supervised| c.stdout().contains(text);
        let waited = tokio::task::block_in_place(|| self.child.wait_for(timeout, PRINT_POLL, &what, printed));
        waited.unwrap_or_else(|e| panic!("{e}\n{}", self.logs()));
    }

    /// Runs to a successful exit and returns its stdout.
    async fn success(&mut self, timeout: Duration) -> String {
        let status = self.exit(timeout).await;
        assert!(status.success(), "{} exited with {status}\n{}", self.name, self.logs());
        self.stdout()
    }
}

impl Drop for Script {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("{}", self.logs());
        }
    }
}

/// `lifelong-adapter` on plant `heater`, started from `model`, listening on `listen` for its
/// subscribers and connecting to the plant at `plant`, with metrics every 0.2 s.
fn adapter_args<'a>(model: &'a str, listen: &'a str, plant: &'a str) -> Vec<&'a str> {
    let mut args = vec!["--model", model, "--plant", "heater", "--listen", listen, "--connect", plant];
    args.extend(["--metrics-interval", "0.2"]);
    args
}

/// `subscriber.py` on plant `heater`, connecting to the adapter at `adapter`, exiting after
/// `updates` weight updates (60 s at most), asking `query_timeout` seconds for the model.
fn follow_args<'a>(adapter: &'a str, updates: &'a str, query_timeout: &'a str) -> Vec<&'a str> {
    let mut args = vec!["--connect", adapter, "--plant", "heater", "--updates", updates];
    args.extend(["--timeout", "60", "--query-timeout", query_timeout]);
    args
}

/// `plant.py` on plant `heater`, listening on `listen`: `samples` samples as fast as they are
/// taken, seeded, fouling from `drift_start` s, once the adapter is there.
fn plant_args<'a>(listen: &'a str, samples: &'a str, seed: &'a str, drift_start: &'a str) -> Vec<&'a str> {
    let mut args = vec!["--listen", listen, "--plant", "heater", "--samples", samples, "--rate", "0"];
    args.extend(["--seed", seed, "--drift", "--drift-start", drift_start, "--wait-for", "adapter"]);
    args
}

fn lifelong(args: &[&str]) -> Output {
    let out = Command::new(support::cli()).args(args).current_dir(support::repo()).output().unwrap();
    assert!(
        out.status.success(),
        "lifelong {}: {}\n{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `lifelong eval --json` and `evaluate.py` of one model on one split agree on every output's
/// error to [`AGREEMENT`]: the numpy forward pass is lifelong's.
async fn assert_numpy_matches_rust(python: &Path, model: &str, data: &str, split: &str, dir: &Path) {
    let rust = eval_json(model, data, split);
    let args = ["--model", model, "--data", data, "--split", split];
    let numpy = Script::spawn(python, "evaluate.py", &args, dir).success(LONG).await;
    let numpy: serde_json::Value = serde_json::from_str(&numpy).unwrap();
    assert_eq!(numpy["n_params"], rust["n_params"], "{model}");
    assert_errors_agree(&format!("{model} on {split}, numpy"), &rust, &numpy);
}

/// `lifelong eval --json` of one model on one split.
fn eval_json(model: &str, data: &str, split: &str) -> serde_json::Value {
    let rust = lifelong(&["eval", "--model", model, "--data", data, "--split", split, "--json"]);
    serde_json::from_slice(&rust.stdout).unwrap()
}

/// Two reports of the error measure name the same outputs and agree on each to [`AGREEMENT`].
fn assert_errors_agree(what: &str, rust: &serde_json::Value, got: &serde_json::Value) {
    let (r, p) = (rust["mse"].as_object().unwrap(), got["mse"].as_object().unwrap());
    assert_eq!(r.keys().collect::<Vec<_>>(), p.keys().collect::<Vec<_>>(), "{what}: the outputs");
    for (name, want) in r {
        let (want, got) = (want.as_f64().unwrap(), p[name].as_f64().unwrap());
        let rel = (got - want).abs() / want.abs().max(f64::MIN_POSITIVE);
        assert!(rel < AGREEMENT, "{what}, {name}: {got:e}, lifelong {want:e} ({rel:e} relative)");
    }
}

#[tokio::test(flavor = "multi_thread")]
#[ignore = "needs the Python venv: run .ci/run"]
async fn the_numpy_forward_pass_gives_lifelong_eval_s_errors() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let data = path(&dir.path().join("data"));
    lifelong(&["dataset", "--out", &data, "--seed", "3"]);
    for model in ["models/lstm.json", "models/gru.json"] {
        assert_numpy_matches_rust(&python, &path(&shipped(model)), &data, "test", dir.path()).await;
    }
}

/// `onnx_predict.py` asks a running adapter for the model in force as ONNX and steps it with
/// onnxruntime over a split: its errors are `lifelong eval`'s to [`AGREEMENT`], and the graph
/// carries the adapter's weights version (0: nothing adapted yet).
#[tokio::test(flavor = "multi_thread")]
#[ignore = "needs the Python venv: run .ci/run"]
async fn the_onnx_model_from_a_running_adapter_gives_lifelong_eval_s_errors() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let data = path(&dir.path().join("data"));
    lifelong(&["dataset", "--out", &data, "--seed", "3"]);
    let model = path(&shipped("models/lstm.json"));
    let listen = ep(free_port());
    let _adapter =
        Proc::spawn(ADAPTER, &["--model", &model, "--plant", "onnx", "--listen", &listen], dir.path());
    let args = ["--connect", &listen, "--plant", "onnx", "--data", &data, "--split", "test"];
    let report = Script::spawn(&python, "onnx_predict.py", &args, dir.path()).success(LONG).await;
    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(report["version"], 0, "{report}");
    assert_errors_agree(
        "the adapter's ONNX model in onnxruntime",
        &eval_json(&model, &data, "test"),
        &report,
    );
}

/// The whole path of a plant that is not written in Rust: recorded, imported, trained on,
/// adapted to, and followed by a Python subscriber that fetches the model in force from the
/// adapter and takes its updates.
#[tokio::test(flavor = "multi_thread")]
#[ignore = "needs the Python venv: run .ci/run"]
async fn a_python_plant_is_recorded_imported_trained_on_adapted_to_and_followed() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| path(&dir.path().join(name));
    let signals = path(&shipped("examples/python/plant.toml"));

    // Record a run of the plant at full speed: every sample kept.
    let plant_ep = ep(free_port());
    let rec = d("heater.mcap");
    let mut recorder =
        Proc::spawn(RECORDER, &["--out", &rec, "--connect", &plant_ep, "--plant", "heater"], dir.path());
    let recorded_args = [
        "--listen",
        &plant_ep,
        "--plant",
        "heater",
        "--samples",
        "1200",
        "--rate",
        "0",
        "--seed",
        "11",
        "--wait-for",
        "recorder",
    ];
    Script::spawn(&python, "plant.py", &recorded_args, dir.path()).success(LONG).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    recorder.stop().await;
    let inspect = lifelong(&["inspect", &rec]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("| lifelong/heater/io | lifelong.IoSample (jsonschema) | json | 1200 |"), "{text}");

    // Import it as a dataset, train a small LSTM, and check numpy against Rust on its data.
    let data = d("data");
    let import = [
        "import",
        "--signals",
        &signals,
        "--mcap",
        &rec,
        "--plant",
        "heater",
        "--out",
        &data,
        "--sequence-samples",
        "200",
        "--washout",
        "20",
    ];
    lifelong(&import);
    let model = d("heater-lstm.json");
    let train = [
        "train", "--model", "lstm", "--data", &data, "--out", &model, "--epochs", "5", "--polish", "0",
        "--hidden", "4", "--quiet",
    ];
    lifelong(&train);
    assert_numpy_matches_rust(&python, &model, &data, "test", dir.path()).await;

    // A check sequence of the fouled plant, then the adapter on a drifting run.
    let check = d("check.csv");
    let check_args =
        ["--offline", "--samples", "300", "--seed", "99", "--drift", "--drift-start", "0", "--csv"];
    let mut check_args = check_args.to_vec();
    check_args.push(&check);
    Script::spawn(&python, "plant.py", &check_args, dir.path()).success(LONG).await;
    let (plant_ep, adapter_ep) = (ep(free_port()), ep(free_port()));
    let checkpoints = d("checkpoints");
    let mut adapter_args = adapter_args(&model, &adapter_ep, &plant_ep);
    adapter_args.extend(["--checkpoint-dir", &checkpoints]);
    let mut adapter = Proc::spawn(ADAPTER, &adapter_args, dir.path());
    let mut follow_args = follow_args(&adapter_ep, "2", "30");
    follow_args.extend(["--check", &check]);
    let mut subscriber = Script::spawn(&python, "subscriber.py", &follow_args, dir.path());
    // The model in force comes from the adapter's answer, not from a file.
    subscriber.printed("from lifelong/heater/model", LONG).await;
    let plant_args = plant_args(&plant_ep, "400", "12", "50");
    let mut plant = Script::spawn(&python, "plant.py", &plant_args, dir.path());
    let followed = subscriber.success(LONG).await;
    plant.success(LONG).await;
    let updates: Vec<&str> = followed.lines().filter(|l| l.starts_with("update: version")).collect();
    assert_eq!(updates.len(), 2, "{followed}");
    assert!(updates.iter().all(|l| l.contains("check mse")), "{followed}");
    adapter.stop().await;
}

/// The parts that need neither the import nor the adapter's model query: the Python plant feeds
/// the adapter (started from a model of the plant shipped beside the example), and the
/// subscriber follows the updates from that file's weights when nobody answers its query.
#[tokio::test(flavor = "multi_thread")]
#[ignore = "needs the Python venv: run .ci/run"]
async fn a_python_subscriber_follows_the_adapter_fed_by_a_python_plant() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let model = path(&shipped("examples/python/heater-lstm.json"));
    let (plant_ep, adapter_ep) = (ep(free_port()), ep(free_port()));
    let mut adapter = Proc::spawn(ADAPTER, &adapter_args(&model, &adapter_ep, &plant_ep), dir.path());
    let mut follow_args = follow_args(&adapter_ep, "3", "2");
    follow_args.extend(["--model", &model]);
    let mut subscriber = Script::spawn(&python, "subscriber.py", &follow_args, dir.path());
    subscriber.printed("model: version", LONG).await;
    let plant_args = plant_args(&plant_ep, "300", "21", "0");
    let mut plant = Script::spawn(&python, "plant.py", &plant_args, dir.path());
    let followed = subscriber.success(LONG).await;
    let published = plant.success(LONG).await;
    assert!(published.contains("published 300 samples on lifelong/heater/io"), "{published}");
    let versions: Vec<&str> = followed.lines().filter(|l| l.starts_with("update: version")).collect();
    assert_eq!(versions.len(), 3, "{followed}");
    adapter.stop().await;
}
