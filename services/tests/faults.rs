//! `lifelong-adapter` refuses a broken or mismatched model or checkpoint file at start: a
//! non-zero exit, an error naming the file and what is wrong, nothing sent or opened on the
//! network, and the refused checkpoint left byte for byte as it was (the last good one is kept
//! for whoever looks into it).

mod support;

use lifelong::adaptation::AdapterConfig;
use lifelong::model_file::ModelFile;
use lifelong::scenario::Scenario;
use lifelong::service::{AdapterCore, SimCore};
use std::path::Path;
use std::time::Duration;
use support::{ep, free_port, shipped, Proc};

const ADAPTER: &str = env!("CARGO_BIN_EXE_lifelong-adapter");
const EXIT: Duration = Duration::from_secs(20);

fn model(name: &str) -> ModelFile {
    ModelFile::from_json(&std::fs::read_to_string(shipped(name)).unwrap()).unwrap()
}

/// The checkpoint a core of `model` with `config` writes after 150 samples, as the daemon
/// writes it.
fn checkpoint_of(model_name: &str, config: AdapterConfig) -> Vec<u8> {
    let mut core = AdapterCore::new(&model(model_name), config).unwrap();
    let scenario = Scenario { duration_s: 15.0, ..Scenario::paper() };
    for (io, _) in SimCore::new(&scenario) {
        core.handle_sample(&io).unwrap();
    }
    assert!(core.version() > 0);
    serde_json::to_vec(&core.checkpoint()).unwrap()
}

/// Runs the adapter as a client of a router that does not exist: if it ever got as far as the
/// network it would fail there, saying so.
async fn start(dir: &Path, extra: &[&str]) -> (bool, String) {
    let router = ep(free_port());
    let mut args = vec!["--mode", "client", "--connect", &router];
    args.extend_from_slice(extra);
    let mut p = Proc::spawn(ADAPTER, &args, dir);
    let status = p.exit(EXIT).await;
    (status.success(), p.log())
}

/// Asserts a refusal before the network whose message names `file` and says `what`.
fn refused(result: (bool, String), file: &Path, what: &str) {
    let (ok, log) = result;
    assert!(!ok, "started anyway; log:\n{log}");
    let error = log.lines().find(|l| l.contains("ERROR")).unwrap_or_else(|| panic!("no error in:\n{log}"));
    assert!(
        error.contains(&file.display().to_string()),
        "the error does not name {}: {error}",
        file.display()
    );
    assert!(error.contains(what), "the error does not say '{what}': {error}");
    assert!(!log.contains("Zenoh"), "it reached the network:\n{log}");
}

#[tokio::test(flavor = "multi_thread")]
async fn broken_model_files_are_refused_before_the_network() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("models/lstm.json")).unwrap();
    let cases: [(&str, String, &str); 5] = [
        ("truncated.json", text[..text.len() / 2].to_string(), "not a valid model file"),
        ("empty.json", String::new(), "not a valid model file"),
        ("array.json", "[1, 2, 3]".into(), "not a valid model file"),
        ("other.json", r#"{"format_version": 1, "model": {"family": "lstm"}}"#.into(), "missing field"),
        (
            "recording.json",
            r#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#.into(),
            "not a valid model file",
        ),
    ];
    for (name, contents, what) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, &contents).unwrap();
        refused(start(dir.path(), &["--model", &path.display().to_string()]).await, &path, what);
    }
    let missing = dir.path().join("missing.json");
    refused(start(dir.path(), &["--model", &missing.display().to_string()]).await, &missing, "cannot read");
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_checkpoints_are_refused_and_kept_as_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let good = checkpoint_of("models/lstm.json", AdapterConfig::default());
    let cases: Vec<(&str, Vec<u8>, &str, Vec<&str>)> = vec![
        ("truncated", good[..good.len() / 3].to_vec(), "is not a checkpoint", vec![]),
        ("empty", Vec::new(), "is not a checkpoint", vec![]),
        ("garbage", (0..4096u32).map(|i| (i * 7919 % 251) as u8).collect(), "valid UTF-8", vec![]),
        ("not a checkpoint", br#"{"format_version": 1}"#.to_vec(), "is not a checkpoint", vec![]),
        (
            "another format",
            String::from_utf8(good.clone())
                .unwrap()
                .replacen("\"format_version\":1", "\"format_version\":99", 1)
                .into(),
            "format_version 99",
            vec![],
        ),
        (
            "another model",
            checkpoint_of("models/gru.json", AdapterConfig::default()),
            "another model",
            vec![],
        ),
        ("other settings", good.clone(), "other adapter settings", vec!["--mu", "0.5"]),
        (
            "another horizon",
            checkpoint_of("models/lstm.json", AdapterConfig { horizon: 5, ..AdapterConfig::default() }),
            "other adapter settings",
            vec![],
        ),
    ];
    for (i, (name, contents, what, extra)) in cases.into_iter().enumerate() {
        let state = dir.path().join(format!("state-{i}"));
        std::fs::create_dir_all(&state).unwrap();
        let file = state.join("reactor2.checkpoint.json");
        std::fs::write(&file, &contents).unwrap();
        let mut args = vec!["--checkpoint-dir".to_string(), state.display().to_string()];
        args.extend(extra.iter().map(|s| s.to_string()));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let result = start(dir.path(), &args).await;
        assert!(!result.0, "{name}: started anyway; log:\n{}", result.1);
        refused(result, &file, what);
        assert_eq!(std::fs::read(&file).unwrap(), contents, "{name}: the refused checkpoint was changed");
        let left: Vec<_> = std::fs::read_dir(&state).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left.len(), 1, "{name}: files beside the checkpoint: {left:?}");
    }

    // The control: the good checkpoint passes, and the adapter goes on to the network.
    let state = dir.path().join("good");
    std::fs::create_dir_all(&state).unwrap();
    std::fs::write(state.join("reactor2.checkpoint.json"), &good).unwrap();
    let (ok, log) = start(dir.path(), &["--checkpoint-dir", &state.display().to_string()]).await;
    assert!(log.contains("resumed from"), "{log}");
    assert!(!ok && log.contains("Zenoh"), "without a router the client stops at the network:\n{log}");
}
