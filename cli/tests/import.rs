//! `lifelong import` as a user runs it: a plant's CSV log with its columns renamed, reordered
//! and padded, imported, trained on and evaluated; a recording's io samples; a bad log refused
//! with its file, line and column and nothing written.

mod support;

use lifelong::plant::System;
use lifelong::signals::Signals;
use std::path::Path;
use std::process::Output;
use support::{lifelong, repo};

fn ok(run: Output) -> String {
    let stderr = String::from_utf8_lossy(&run.stderr).to_string();
    assert!(run.status.success(), "{stderr}");
    stderr
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Sequences small enough for the tests' short logs.
const SMALL: [&str; 4] = ["--sequence-samples", "100", "--washout", "10"];

/// `lifelong import --signals SIGNALS --out OUT` with the source and the other flags in `rest`.
fn import(signals: &Path, out: &Path, rest: &[&str]) -> Output {
    let mut args = vec!["import", "--signals", s(signals), "--out", s(out)];
    args.extend_from_slice(rest);
    lifelong(&args)
}

/// The simulated quadruple tank's log, as a plant's logger might write it: time in `time`
/// starting at 50 s, columns in another order, an extra column, and 5 rows missing after row
/// 700 (a gap).
fn write_log(dir: &Path) -> std::path::PathBuf {
    let sim = dir.join("sim.csv");
    let scenario = repo().join("scenarios/quadtank-drift.toml");
    ok(lifelong(&["simulate", "--system", "quadtank", "--scenario", s(&scenario), "--out", s(&sim)]));
    let text = std::fs::read_to_string(&sim).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,v1,v2,h1,h2"));
    let mut log = String::from("h2,time,status,v2,h1,v1\n");
    for (k, line) in lines.enumerate().filter(|(k, _)| !(700..705).contains(k)) {
        let c: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        log.push_str(&format!("{},{},ok{k},{},{},{}\n", c[4], c[0] + 50.0, c[2], c[3], c[1]));
    }
    let logs = dir.join("logs");
    std::fs::create_dir(&logs).unwrap();
    std::fs::write(logs.join("day1.csv"), log).unwrap();
    logs
}

fn write_signals(dir: &Path, signals: &Signals) -> std::path::PathBuf {
    let path = dir.join("plant.toml");
    std::fs::write(&path, toml::to_string(signals).unwrap()).unwrap();
    path
}

#[test]
fn a_csv_log_is_imported_trained_on_and_evaluated() {
    let dir = tempfile::tempdir().unwrap();
    let logs = write_log(dir.path());
    let quadtank = Signals { time_column: Some("time".into()), ..System::Quadtank.signals() };
    let signals = write_signals(dir.path(), &quadtank);
    let import_seeded = |out: &Path, seed: &str| {
        let rest =
            [&["--csv", s(&logs), "--validation-fraction", "0.2", "--seed", seed][..], &SMALL].concat();
        import(&signals, out, &rest)
    };
    let (data, again) = (dir.path().join("data"), dir.path().join("again"));
    let summary = ok(import_seeded(&data, "3"));
    // 1495 rows in segments of 700 and 795: 7 + 7 sequences and a remainder of 95 kept.
    assert!(summary.contains("1495 rows read in 2 segments, 15 sequences"), "{summary}");
    assert!(summary.contains("9 train, 3 validation, 3 test"), "{summary}");
    assert!(summary.contains("0 samples dropped"), "{summary}");
    ok(import_seeded(&again, "3"));

    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data.join("dataset.json")).unwrap()).unwrap();
    assert!(manifest.get("system").is_none());
    assert_eq!(
        (manifest["washout_samples"].as_u64(), manifest["samples_per_sequence"].as_u64()),
        (Some(10), Some(100))
    );
    let splits: Vec<&str> =
        manifest["splits"].as_array().unwrap().iter().map(|s| s["split"].as_str().unwrap()).collect();
    assert_eq!(splits, ["train", "validation", "test"]);
    for entry in manifest["splits"].as_array().unwrap() {
        for file in entry["files"].as_array().unwrap() {
            let file = file.as_str().unwrap();
            let (a, b) =
                (std::fs::read_to_string(data.join(file)).unwrap(), std::fs::read(again.join(file)).unwrap());
            assert_eq!(a.as_bytes(), b, "{file} differs for the same seed");
            let mut rows = a.lines();
            assert_eq!(rows.next(), Some("t,v1,v2,h1,h2"));
            assert!(rows.next().unwrap().starts_with("0,"), "{file}: times restart at 0");
        }
    }

    let model = dir.path().join("gru.json");
    let trained = ok(lifelong(&[
        "train",
        "--model",
        "gru",
        "--data",
        s(&data),
        "--out",
        s(&model),
        "--epochs",
        "2",
        "--polish",
        "0",
        "--hidden",
        "3",
        "--quiet",
    ]));
    assert!(trained.contains("on 9 sequences, validating on 3"), "{trained}");
    for split in ["test", "validation"] {
        let eval = lifelong(&["eval", "--model", s(&model), "--data", s(&data), "--split", split, "--json"]);
        ok(eval.clone());
        let report: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
        assert!(report["mse"]["avg"].as_f64().unwrap().is_finite());
    }
    // No drift split: Table II has the test split alone.
    let compared = lifelong(&["compare", "--model", s(&model), "--data", s(&data), "--json"]);
    ok(compared.clone());
    let rows: serde_json::Value = serde_json::from_slice(&compared.stdout).unwrap();
    assert!(rows[0]["before"]["h2"].as_f64().unwrap().is_finite());
    assert!(rows[0].get("after").is_none(), "{rows}");
}

#[test]
fn a_bad_log_is_refused_with_file_line_and_column_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let logs = write_log(dir.path());
    let signals = write_signals(
        dir.path(),
        &Signals { time_column: Some("time".into()), ..System::Quadtank.signals() },
    );
    let log = logs.join("day1.csv");
    let good = std::fs::read_to_string(&log).unwrap();
    let out = dir.path().join("data");
    let cases: [(String, &str); 4] = [
        (good.replace(",ok3,", ",ok3,x"), ":5, column 4 (v2): not a number"),
        (good.replace("h2,time", "level2,time"), ":1: no column 'h2'"),
        (
            good.replace(",56,ok3,", ",52,ok3,"),
            ":5, column 2 (time): time 52 does not advance past the previous row's 54",
        ),
        (good.lines().take(50).collect::<Vec<_>>().join("\n"), "cannot give 2 splits"),
    ];
    for (text, expected) in cases {
        std::fs::write(&log, text).unwrap();
        let run = import(&signals, &out, &[&["--csv", s(&log)][..], &SMALL].concat());
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success());
        assert!(stderr.contains(expected), "{stderr}");
        assert!(!expected.starts_with(':') || stderr.contains("day1.csv:"), "{stderr}");
        assert!(!out.exists(), "nothing is written");
    }
}

#[test]
fn a_recordings_io_samples_are_imported() {
    let dir = tempfile::tempdir().unwrap();
    let signals = write_signals(dir.path(), &Signals::reactor2());
    let recording = repo().join("recordings/reference.mcap");
    let out = dir.path().join("data");
    let summary =
        ok(import(&signals, &out, &[&["--mcap", s(&recording), "--plant", "reactor2"][..], &SMALL].concat()));
    assert!(summary.contains("rows read in"), "{summary}");
    let manifest = std::fs::read_to_string(out.join("dataset.json")).unwrap();
    let manifest = lifelong::data::DatasetManifest::from_json(&manifest).unwrap();
    assert_eq!(manifest.signals, Signals::reactor2());
    assert!(manifest.split(lifelong::data::Split::Test).is_some_and(|s| !s.files.is_empty()));
    let wrong = import(&signals, &out, &["--mcap", s(&recording), "--plant", "reactor9", "--force"]);
    assert!(String::from_utf8_lossy(&wrong.stderr).contains("no io sample of this plant"));
}
