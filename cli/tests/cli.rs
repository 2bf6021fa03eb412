//! The `lifelong` command as a user runs it: simulate against the reference vectors, datasets,
//! and refusal of bad input with the file, line and column named and no output left behind.

mod support;

use std::path::{Path, PathBuf};
use support::{lifelong, repo};

fn reference(name: &str) -> PathBuf {
    repo().join("tests/reference").join(name)
}

fn read_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect()
}

fn max_relative_output_error(a: &Path, b: &Path) -> f64 {
    let (ra, rb) = (read_rows(a), read_rows(b));
    assert_eq!(ra.len(), rb.len());
    ra.iter()
        .zip(&rb)
        .flat_map(|(x, y)| (7..11).map(move |i| (x[i] - y[i]).abs() / y[i].abs()))
        .fold(0.0, f64::max)
}

#[test]
fn simulate_reproduces_both_reference_vectors() {
    let dir = tempfile::tempdir().unwrap();
    for (file, drift) in [("plant_nominal_seed7.csv", None), ("plant_drift_seed7.csv", Some("paper"))] {
        let (input, out) = (reference(file), dir.path().join(file));
        let mut args = vec!["simulate", "--inputs", input.to_str().unwrap(), "--out", out.to_str().unwrap()];
        if let Some(d) = drift {
            args.extend(["--drift", d]);
        }
        let run = lifelong(&args);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        let err = max_relative_output_error(&out, &reference(file));
        assert!(err < 1e-6, "{file}: {err:e}");
    }
    // Without the drift the drift vector is not reproduced: the comparison can fail.
    let out = dir.path().join("undrifted.csv");
    let run = lifelong(&[
        "simulate",
        "--inputs",
        reference("plant_drift_seed7.csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success());
    assert!(max_relative_output_error(&out, &reference("plant_drift_seed7.csv")) > 1e-4);
}

#[test]
fn simulate_adds_seeded_noise_and_accepts_input_only_files() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in.csv");
    let text: String = std::fs::read_to_string(reference("plant_nominal_seed7.csv"))
        .unwrap()
        .lines()
        .map(|l| l.split(',').take(7).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    std::fs::write(&inputs, text).unwrap();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec!["simulate", "--inputs", inputs.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(extra);
        assert!(lifelong(&args).status.success());
        out
    };
    // Input-only: the documented default initial state is the reference's, so outputs match.
    let clean = run("clean.csv", &[]);
    assert!(max_relative_output_error(&clean, &reference("plant_nominal_seed7.csv")) < 1e-6);
    let a = run("a.csv", &["--noise", "0.1,0.001,0.001,0.5", "--seed", "3"]);
    let b = run("b.csv", &["--noise", "0.1,0.001,0.001,0.5", "--seed", "3"]);
    let c = run("c.csv", &["--noise", "0.1,0.001,0.001,0.5", "--seed", "4"]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    let (noisy, clean) = (read_rows(&a), read_rows(&clean));
    let sd_t2 = (noisy.iter().zip(&clean).map(|(n, c)| (n[10] - c[10]).powi(2)).sum::<f64>()
        / noisy.len() as f64)
        .sqrt();
    assert!((sd_t2 - 0.5).abs() < 0.05, "{sd_t2}");
}

/// Runs simulate on `csv` and checks the refusal: non-zero exit, every `expected` fragment in
/// the message, and no output file.
fn assert_refused(csv: &str, extra: &[&str], expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("bad.csv");
    std::fs::write(&input, csv).unwrap();
    let out = dir.path().join("out.csv");
    let mut args = vec!["simulate", "--inputs", input.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(extra);
    let run = lifelong(&args);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "accepted: {csv}");
    for e in expected {
        assert!(stderr.contains(e), "'{e}' not in: {stderr}");
    }
    assert!(!out.exists(), "output left behind");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1 + extra.iter().filter(|a| a.ends_with(".toml")).count()
    );
}

const HEADER: &str = "t,H1,xA1,xB1,T1,F20,Q2,H2,xA2,xB2,T2\n";
const ROW0: &str = "0,25,0.6,0.35,420,5,0,35,0.55,0.38,400\n";

#[test]
fn bad_sequence_files_are_refused_with_line_and_column() {
    let ok1 = "0.1,25,0.6,0.35,420,5,0,35,0.55,0.38,400\n";
    assert_refused(
        &format!("{HEADER}{ROW0}0.1,25,0.6,0.35,420,5,0,35,0.55,0.38\n"),
        &[],
        &["bad.csv", "line 3", "missing columns"],
    );
    // Line 3, a row with one field spoilt: (the text replaced, its replacement, what the error names).
    let spoilt: [(&str, &str, &[&str]); 5] = [
        ("400\n", "400,1\n", &["bad.csv", "line 3", "extra columns"]),
        (",420,", ",4x0,", &["bad.csv", "line 3", "column 5 (T1)", "not a number"]),
        (",5,", ",inf,", &["line 3", "column 6 (F20)", "not a finite"]),
        (",0.55,", ",NaN,", &["line 3", "column 9 (xA2)", "not a finite"]),
        ("0.1,", "0.15,", &["line 3", "column 1 (t)", "wrong time step"]),
    ];
    for (field, by, expected) in spoilt {
        assert_refused(&format!("{HEADER}{ROW0}{}", ok1.replace(field, by)), &[], expected);
    }
    assert_refused(&HEADER.replace("xB1", "xC1"), &[], &["line 1", "column 4 (xB1)"]);
}

#[test]
fn a_scenario_file_is_a_drift_file_of_its_own_plant() {
    let dir = tempfile::tempdir().unwrap();
    let input = reference("quadtank/quadtank-k1-drift.csv");
    let scenario = repo().join("scenarios/quadtank-drift.toml");
    let run_with = |system: &str, drift: &str, out: &Path| {
        let input = input.to_str().unwrap();
        lifelong(&[
            "simulate",
            "--system",
            system,
            "--inputs",
            input,
            "--out",
            out.to_str().unwrap(),
            "--drift",
            drift,
        ])
    };
    // The scenario's [[drift]] is the tank's benchmark drift: the same outputs, byte for byte.
    let (from_scenario, benchmark) = (dir.path().join("scenario.csv"), dir.path().join("benchmark.csv"));
    for (drift, out) in [(scenario.to_str().unwrap(), &from_scenario), ("benchmark", &benchmark)] {
        let run = run_with("quadtank", drift, out);
        assert!(run.status.success(), "{drift}: {}", String::from_utf8_lossy(&run.stderr));
    }
    assert_eq!(std::fs::read(&from_scenario).unwrap(), std::fs::read(&benchmark).unwrap());
    // A scenario of another plant is refused, and the error says what is meant.
    let refused = dir.path().join("refused.csv");
    let run = run_with("reactor2", scenario.to_str().unwrap(), &refused);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    for e in ["quadtank-drift.toml is a scenario file", "plant is the quadtank", "--scenario"] {
        assert!(stderr.contains(e), "'{e}' not in: {stderr}");
    }
    assert!(!refused.exists());
}

#[test]
fn unknown_drift_parameters_are_refused_with_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let drift = dir.path().join("drift.toml");
    std::fs::write(&drift, "[[drift]]\nparameter = \"kZ\"\nshape = \"step\"\nt = 1.0\nto = 0.3\n").unwrap();
    let text = format!("{HEADER}{ROW0}");
    // The drift file lives in its own directory; assert_refused counts only its own.
    let run_dir = tempfile::tempdir().unwrap();
    let input = run_dir.path().join("in.csv");
    std::fs::write(&input, text).unwrap();
    let out = run_dir.path().join("out.csv");
    let run = lifelong(&[
        "simulate",
        "--inputs",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--drift",
        drift.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    for e in ["drift.toml", "line 2", "column", "kZ"] {
        assert!(stderr.contains(e), "'{e}' not in: {stderr}");
    }
    assert!(!out.exists());
}

#[test]
fn dataset_is_byte_identical_for_a_seed_and_refuses_to_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for d in [&a, &b] {
        let run = lifelong(&["dataset", "--out", d.to_str().unwrap(), "--seed", "5"]);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    }
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("dataset.json")).unwrap()).unwrap();
    let mut files = vec!["dataset.json".to_string()];
    for (split, count) in [("train", 100), ("test", 36), ("drift", 35)] {
        let entry = manifest["splits"].as_array().unwrap().iter().find(|s| s["split"] == split).unwrap();
        let listed: Vec<String> =
            entry["files"].as_array().unwrap().iter().map(|f| f.as_str().unwrap().to_string()).collect();
        assert_eq!(listed.len(), count);
        assert_eq!(std::fs::read_dir(a.join(split)).unwrap().count(), count);
        files.extend(listed);
    }
    for f in &files {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
    assert_eq!(read_rows(&a.join("drift/drift_000.csv")).len(), 1000);
    let again = lifelong(&["dataset", "--out", a.to_str().unwrap(), "--seed", "6"]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert!(lifelong(&["dataset", "--out", a.to_str().unwrap(), "--seed", "6", "--force"]).status.success());
    assert_ne!(
        std::fs::read(a.join("train/train_000.csv")).unwrap(),
        std::fs::read(b.join("train/train_000.csv")).unwrap()
    );
}

#[test]
fn every_subcommand_has_help() {
    for sub in ["simulate", "dataset", "import", "schemas"] {
        let run = lifelong(&[sub, "--help"]);
        assert!(run.status.success());
        assert!(String::from_utf8_lossy(&run.stdout).contains("Usage: lifelong"));
    }
}

#[test]
fn bench_writes_every_figure_finite() {
    // The tiny internal size: every section runs (services included) without asserting speeds.
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("bench.json");
    let run = lifelong(&["bench", "--smoke", "--json", json.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout);
    let tables = [
        "MHE update latency",
        "Recorder throughput",
        "io sample latency",
        "Adapter resident memory",
        "fleet:",
        "A fleet registered over Zenoh",
        "MPC step",
        "MPC over Zenoh",
    ];
    for table in tables {
        assert!(stdout.contains(table), "no {table} table in:\n{stdout}");
    }
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // Three plants: every window solved, whatever the speed.
    let trial = &report["fleet"]["trials"][0];
    assert_eq!(trial["plants"], 3);
    assert_eq!(trial["windows_solved"], trial["windows_expected"]);
    assert!(trial["windows_expected"].as_u64().unwrap() >= 3);
    for key in [
        "mhe_solve_ms_median",
        "mhe_default_solve_ms_median",
        "sample_latency_p99_ms",
        "sample_latency_median_ms",
        "recorder_msgs_per_s",
        "recorder_zenoh_msgs_per_s",
        "adapter_rss_ratio",
        "adapter_per_plant_kib",
        "registry_per_plant_kib",
        "registry_rss_mib",
        "mpc_step_ms_median",
        "mpc_step_ms_p99",
        "mpc_command_latency_p99_ms",
    ] {
        let v = report[key].as_f64().unwrap_or_else(|| panic!("{key} is not a number: {}", report[key]));
        assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
    }
    assert!(report["machine"]["cores"].as_u64().unwrap() >= 1);
    assert!(report["machine"]["cpu_model"].is_string());
    assert_eq!(
        report["mhe"]["rows"].as_array().unwrap().len(),
        16,
        "4 families × (3 horizons + the default)"
    );
    assert!(!report["mhe"]["reference"].as_array().unwrap().is_empty());
    let recorder = &report["recorder"];
    assert_eq!(recorder["in_process"]["read_back"], recorder["in_process"]["messages"]);
    assert_eq!(recorder["zenoh"]["read_back"], recorder["zenoh"]["messages"]);
    assert!(report["latency"]["received"].as_u64().unwrap() > 0);
    assert!(report["memory"]["points"].as_array().unwrap().len() >= 2);
    // Twenty plants registered over Zenoh: every one of them, every window solved.
    let registry = &report["registry"];
    assert_eq!(registry["plants"], 20);
    let windows = registry["windows_each"].as_u64().unwrap();
    let full = lifelong::adaptation::AdapterConfig::default().windows_until_full() as u64;
    assert!(windows > full, "probation's {full} windows and one more, not {windows}");
    assert_eq!(registry["windows_solved"].as_u64().unwrap(), 20 * windows);
}

/// A cache directory for retrained models and training settings of one epoch and no polish:
/// the path of a retraining without its minutes.
fn tiny_retraining(dir: &Path) -> (PathBuf, PathBuf) {
    let tiny = dir.join("tiny-training.toml");
    std::fs::write(&tiny, "epochs = 1\npolish_iterations = 0\n").unwrap();
    (dir.join("retrained"), tiny)
}

#[test]
fn a_scenario_is_compared_with_the_model_retrained_on_its_own_end() {
    let dir = tempfile::tempdir().unwrap();
    // kB drifts over [100, 110] s and updates go on to 130 s.
    let scenario = dir.path().join("kB.toml");
    std::fs::write(
        &scenario,
        "name = \"kB\"\nduration_s = 130.0\nseed = 7\nadapt_between_s = [100.0, 130.0]\n[[drift]]\n\
         parameter = \"kB\"\nshape = \"ramp\"\nt_start = 100.0\nt_end = 110.0\nto = 0.084\n",
    )
    .unwrap();
    let (cache, tiny) = tiny_retraining(dir.path());
    let run = lifelong(&[
        "sweep",
        "--scenario",
        scenario.to_str().unwrap(),
        "--rows",
        "0.1:10",
        "--retrained-cache",
        cache.to_str().unwrap(),
        "--retrain-config",
        tiny.to_str().unwrap(),
        "--json",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    // Not the shipped model retrained on kA's drift: one trained on kB's end, in the cache.
    let path = report["retrained_model"].as_str().unwrap();
    assert!(path.starts_with(cache.to_str().unwrap()) && path.contains("reactor2-"), "{path}");
    let recipe = std::fs::read_to_string(path.replace(".json", ".recipe.json")).unwrap();
    assert!(recipe.contains("\"kB\":0.084"), "{recipe}");
    let retrained = report["retrained"]["avg"].as_f64().unwrap();
    let before = report["unadapted"]["before"]["avg"].as_f64().unwrap();
    for row in report["rows"].as_array().unwrap().iter().chain([&report["naive"]]) {
        let (end, drift_end) =
            (row["mse"]["avg"].as_f64().unwrap(), row["adapted_at_drift_end"]["avg"].as_f64().unwrap());
        assert_eq!(row["drift_end_s"].as_f64().unwrap(), 110.0);
        assert_eq!(row["ratio_to_before"].as_f64().unwrap(), end / before);
        assert_eq!(row["ratio_to_before_at_drift_end"].as_f64().unwrap(), drift_end / before);
        assert_eq!(row["ratio_to_retrained"].as_f64().unwrap(), end / retrained);
        assert_eq!(row["ratio_to_retrained_at_drift_end"].as_f64().unwrap(), drift_end / retrained);
        // Updates after the drift's end: the model there is not the run's last.
        assert_ne!(end, drift_end, "{row}");
    }
    // Without a retrained model the ratios to it are left out.
    let run = lifelong(&[
        "sweep",
        "--scenario",
        scenario.to_str().unwrap(),
        "--rows",
        "0.1:10",
        "--no-retrained",
        "--json",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!(report.get("retrained").is_none() && report["rows"][0].get("ratio_to_retrained").is_none());
    assert!(report["rows"][0]["ratio_to_before_at_drift_end"].as_f64().is_some());
}

#[test]
fn bench_only_writes_the_figures_of_the_sections_it_ran() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("mhe.json");
    let run = lifelong(&["bench", "--smoke", "--only", "mhe,recorder", "--json", json.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The keys of a full report for the two sections, nothing of the others.
    for key in [
        "mhe_solve_ms_median",
        "mhe_default_solve_ms_median",
        "recorder_msgs_per_s",
        "recorder_zenoh_msgs_per_s",
    ] {
        let v = report[key].as_f64().unwrap_or_else(|| panic!("{key} is not a number: {}", report[key]));
        assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
    }
    assert_eq!(report["mhe"]["rows"].as_array().unwrap().len(), 16);
    assert_eq!(report["recorder"]["in_process"]["read_back"], report["recorder"]["in_process"]["messages"]);
    for absent in [
        "memory",
        "latency",
        "fleet",
        "registry",
        "soak",
        "fleet_max_plants",
        "sample_latency_p99_ms",
        "adapter_rss_ratio",
        "registry_rss_mib",
    ] {
        assert!(report.get(absent).is_none(), "{absent} in a run of mhe and recorder: {}", report[absent]);
    }
    assert!(report["machine"]["cores"].as_u64().unwrap() >= 1);
}

#[test]
fn the_suite_scores_every_scenario_and_setting_and_refuses_a_bad_file() {
    let dir = tempfile::tempdir().unwrap();
    let suite = dir.path().join("suite");
    std::fs::create_dir(&suite).unwrap();
    // The paper's drift cut at 130 s, and a noisy plant that does not drift.
    let drift =
        "name = \"short\"\nduration_s = 130.0\nseed = 7\n[[drift]]\nparameter = \"kA\"\nshape = \"ramp\"\n\
                 t_start = 100.0\nt_end = 200.0\nto = 0.326\n";
    let still = "name = \"still\"\nduration_s = 130.0\nseed = 7\nadapt_between_s = [100.0, 130.0]\n\
                 [noise]\nH2 = 0.02\nxA2 = 0.0005\nxB2 = 0.0005\nT2 = 0.05\n";
    std::fs::write(suite.join("a-drift.toml"), drift).unwrap();
    std::fs::write(suite.join("b-still.toml"), still).unwrap();
    std::fs::write(suite.join("notes.txt"), "not a scenario").unwrap();
    let setting = dir.path().join("mu10.toml");
    std::fs::write(&setting, "mu = 10.0\n").unwrap();
    let (cache, tiny) = tiny_retraining(dir.path());
    let sweep = || {
        lifelong(&[
            "sweep",
            "--suite",
            suite.to_str().unwrap(),
            "--setting",
            setting.to_str().unwrap(),
            "--retrained-cache",
            cache.to_str().unwrap(),
            "--retrain-config",
            tiny.to_str().unwrap(),
            "--json",
        ])
    };
    let run = sweep();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    // Two scenarios, two plants at their end: kA drifted and the nominal one, each trained once.
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(stderr.matches("training the retrained LSTM").count(), 2, "{stderr}");
    let cached: Vec<_> = std::fs::read_dir(&cache).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(cached.len(), 4, "two models and their recipes: {cached:?}");
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let rows = report["rows"].as_array().unwrap();
    let names: Vec<(String, String)> = rows
        .iter()
        .map(|r| (r["scenario"].as_str().unwrap().into(), r["setting"].as_str().unwrap().into()))
        .collect();
    let expected: Vec<(String, String)> = ["a-drift", "b-still"]
        .iter()
        .flat_map(|s| ["default", "paper", "mu10"].map(|t| (s.to_string(), t.to_string())))
        .collect();
    assert_eq!(names, expected);
    for r in rows {
        let (after, adapted) =
            (r["unadapted_after"]["avg"].as_f64().unwrap(), r["adapted_after"]["avg"].as_f64().unwrap());
        assert!((r["reduction"].as_f64().unwrap() - (1.0 - adapted / after)).abs() < 1e-12);
        assert!(r["harm_ratio"].as_f64().unwrap() >= 1.0, "{r}");
        assert_eq!(r["updates"].as_u64().unwrap(), 30, "updates for t in [100, 130) s");
        // Updates stop at the run's end, which is where both runs end their drift's scoring.
        assert_eq!(r["drift_end_s"].as_f64().unwrap(), 130.0);
        assert_eq!(r["adapted_at_drift_end"], r["adapted_after"]);
        let retrained = r["retrained_after"]["avg"].as_f64().unwrap();
        let ratio = r["ratio_to_retrained"].as_f64().unwrap();
        assert!((ratio - adapted / retrained).abs() <= 1e-12 * ratio, "{r}");
        assert_eq!(r["ratio_to_retrained_at_drift_end"], r["ratio_to_retrained"]);
        assert!(r["retrained_model"].as_str().unwrap().starts_with(cache.to_str().unwrap()));
    }
    // The drift's plant and the still one have different retrained models.
    assert_ne!(rows[0]["retrained_model"], rows[3]["retrained_model"]);
    assert_ne!(rows[0]["retrained_after"], rows[3]["retrained_after"]);
    // A second run reads the cache instead of training, and scores the same.
    let again = sweep();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    assert!(!String::from_utf8_lossy(&again.stderr).contains("training the retrained"));
    let again: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    for (a, b) in again["rows"].as_array().unwrap().iter().zip(rows) {
        for key in ["adapted_after", "retrained_after", "ratio_to_retrained", "retrained_model"] {
            assert_eq!(a[key], b[key], "{key}");
        }
    }
    // The paper's first windows of the drift harm the model; the default's do less.
    let harm = |i: usize| rows[i]["harm_ratio"].as_f64().unwrap();
    assert!(harm(1) > 2.0, "paper: {}", harm(1));
    assert!(harm(0) < harm(1), "default {} against paper {}", harm(0), harm(1));

    std::fs::write(suite.join("c-bad.toml"), "duration_s = 100.0\n[parameters]\nkZ = 1.0\n").unwrap();
    let run = lifelong(&["sweep", "--suite", suite.to_str().unwrap()]);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("c-bad.toml") && stderr.contains("kZ"), "{stderr}");
    assert!(run.stdout.is_empty(), "nothing is printed before every file is read");
}

#[test]
fn the_suite_runs_every_scenario_once_per_seed_and_reports_the_worst() {
    let dir = tempfile::tempdir().unwrap();
    let still = "name = \"still\"\nduration_s = 120.0\nseed = 7\nadapt_between_s = [100.0, 120.0]\n\
                 [noise]\nH2 = 0.02\nxA2 = 0.0005\nxB2 = 0.0005\nT2 = 0.05\n";
    std::fs::write(dir.path().join("still.toml"), still).unwrap();
    let suite = dir.path().to_str().unwrap();
    let rows = |extra: &[&str]| -> Vec<serde_json::Value> {
        let run = lifelong(&[&["sweep", "--suite", suite, "--json", "--no-retrained"], extra].concat());
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        report["rows"].as_array().unwrap().clone()
    };
    let own = rows(&[]);
    assert!(own.iter().all(|r| r.get("seed").is_none()), "no seed field without --seeds");
    assert!(own.iter().all(|r| r.get("ratio_to_retrained").is_none() && r.get("retrained_model").is_none()));
    let seeded = rows(&["--seeds", "7,8"]);
    let labels: Vec<(u64, &str)> =
        seeded.iter().map(|r| (r["seed"].as_u64().unwrap(), r["setting"].as_str().unwrap())).collect();
    assert_eq!(labels, [(7, "default"), (7, "paper"), (8, "default"), (8, "paper")]);
    // Seed 7 is the file's own; seed 8 draws other inputs and noise.
    let adapted = |r: &serde_json::Value| r["adapted_after"]["avg"].as_f64().unwrap();
    assert_eq!(adapted(&seeded[1]), adapted(&own[1]));
    assert_ne!(adapted(&seeded[3]), adapted(&seeded[1]));
    // The table of worst seeds gives the paper's larger harm ratio of the two.
    let run = lifelong(&["sweep", "--suite", suite, "--seeds", "7,8", "--no-retrained"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let table = String::from_utf8_lossy(&run.stdout);
    let worst = seeded[1]["harm_ratio"].as_f64().unwrap().max(seeded[3]["harm_ratio"].as_f64().unwrap());
    let line = table.lines().find(|l| l.starts_with("| still | paper | 2 |")).unwrap_or_default();
    assert!(line.ends_with(&format!("| {worst:.2} |")), "{table}");
    // So does the summary of each setting, with the seed it comes from and the windows its
    // updates put in force on the plant that does not drift.
    let worst_seed = if seeded[1]["harm_ratio"].as_f64() >= seeded[3]["harm_ratio"].as_f64() { 7 } else { 8 };
    let in_force = seeded[1]["accepted"].as_u64().unwrap() + seeded[3]["accepted"].as_u64().unwrap();
    let summary = table.split("Each setting over the suite").nth(1).unwrap_or_default();
    let line = summary.lines().find(|l| l.starts_with("| reactor2 | paper |")).unwrap_or_default();
    assert!(line.contains(&format!("| {worst:.2} (still, seed {worst_seed}) | {in_force} |")), "{table}");
}

fn shipped_model(name: &str) -> String {
    repo().join("models").join(name).display().to_string()
}

/// The files of a directory, by name.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn export_writes_an_onnx_graph_that_decodes_with_its_inputs_outputs_and_metadata() {
    use lifelong::export::onnx::proto::ModelProto;
    use prost::Message;
    let dir = tempfile::tempdir().unwrap();
    let (out, check) = (dir.path().join("lstm.onnx"), dir.path().join("check.json"));
    let model = shipped_model("lstm.json");
    let run = lifelong(&[
        "export",
        "--model",
        &model,
        "--format",
        "onnx",
        "--out",
        out.to_str().unwrap(),
        "--check-vector",
        check.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(listing(dir.path()), ["check.json", "lstm.onnx"]);
    let onnx = ModelProto::decode(std::fs::read(&out).unwrap().as_slice()).unwrap();
    let graph = onnx.graph.as_ref().unwrap();
    let names = |v: &[lifelong::export::onnx::proto::ValueInfoProto]| {
        v.iter().map(|v| v.name.clone()).collect::<Vec<_>>()
    };
    assert_eq!(
        (names(&graph.input), names(&graph.output)),
        (vec!["x".to_string(), "u".into()], vec!["x_next".to_string(), "y".into()])
    );
    let meta =
        |key: &str| onnx.metadata_props.iter().find(|e| e.key == key).map(|e| e.value.clone()).unwrap();
    assert_eq!(meta("input_names"), r#"["H1","xA1","xB1","T1","F20","Q2"]"#);
    assert_eq!(meta("output_names"), r#"["H2","xA2","xB2","T2"]"#);
    assert_eq!(
        (meta("tau"), meta("weights_version"), meta("io_scaling")),
        ("0.1".into(), "0".into(), "physical".into())
    );
    let x0: Vec<f64> = serde_json::from_str(&meta("initial_state")).unwrap();
    assert_eq!(x0, vec![0.0; 20]);
    let vector: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&check).unwrap()).unwrap();
    let sequences = vector["sequences"].as_array().unwrap();
    assert_eq!(sequences.len(), 2);
    assert_eq!(sequences[0]["outputs"].as_array().unwrap().len(), 200);
    assert_eq!(sequences[1]["x0"], sequences[0]["final_state"]);
}

#[test]
fn export_refuses_an_unknown_format_an_unwritable_path_and_a_bad_model_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let model = shipped_model("gru.json");
    let export = |model: &str, format: &str, out: &Path| {
        let run = lifelong(&["export", "--model", model, "--format", format, "--out", out.to_str().unwrap()]);
        assert!(!run.status.success(), "{format} to {} succeeded", out.display());
        String::from_utf8_lossy(&run.stderr).into_owned()
    };
    let out = dir.path().join("gru.onnx");
    let err = export(&model, "tflite", &out);
    assert!(err.contains("unknown export format 'tflite' (known: onnx)"), "{err}");
    // A directory that does not exist, and a path that is a directory.
    let missing = dir.path().join("no-such-dir").join("gru.onnx");
    let err = export(&model, "onnx", &missing);
    assert!(err.contains(&format!("cannot write the onnx model to {}", missing.display())), "{err}");
    std::fs::create_dir(dir.path().join("taken")).unwrap();
    let taken = dir.path().join("taken");
    let err = export(&model, "onnx", &taken);
    assert!(err.contains(&format!("cannot write the onnx model to {}", taken.display())), "{err}");
    // A model file cut short: named, and the file already at the output left as it was.
    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, &std::fs::read_to_string(&model).unwrap()[..500]).unwrap();
    std::fs::write(&out, "old").unwrap();
    let err = export(broken.to_str().unwrap(), "onnx", &out);
    assert!(err.contains(&broken.display().to_string()), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
    assert_eq!(listing(dir.path()), ["broken.json", "gru.onnx", "taken"]);
    assert!(listing(&taken).is_empty());
}

/// The quadruple tank's closed-loop scenario cut to 500 s, its drift over [150, 300] s.
fn short_tank_control(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("scenarios/control/quadtank.toml")).unwrap();
    let short = text
        .replace("duration_s = 3000.0", "duration_s = 500.0")
        .replace("t_start = 1000.0", "t_start = 150.0")
        .replace("t_end = 2000.0", "t_end = 300.0");
    assert_ne!(short, text, "the shipped scenario's duration and drift are where the test expects");
    let path = dir.join("tank-control.toml");
    std::fs::write(&path, short).unwrap();
    path
}

#[test]
fn control_tracks_with_every_controller_and_draws_its_figures() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = short_tank_control(dir.path());
    let figures = dir.path().join("figures");
    let run = lifelong(&[
        "control",
        "--system",
        "quadtank",
        "--scenario",
        scenario.to_str().unwrap(),
        "--json",
        "--figures",
        figures.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let rows = report["rows"].as_array().unwrap();
    let label = |r: &serde_json::Value| format!("{} {} {}", r["controller"], r["model"], r["offset_free"]);
    let labels: Vec<String> = rows.iter().map(label).collect();
    for want in [
        r#""mpc" "unadapted" true"#,
        r#""mpc" "adapted (default)" true"#,
        r#""mpc" "adapted (paper)" true"#,
        r#""mpc" "retrained" true"#,
        r#""mpc" "unadapted" false"#,
        r#""pi" "none" true"#,
    ] {
        assert!(labels.iter().any(|l| l == want), "no row {want}: {labels:?}");
    }
    for row in rows {
        for part in ["ise", "ise_before_drift", "ise_after_drift"] {
            for output in ["h1", "h2", "avg"] {
                let v =
                    row[part][output].as_f64().unwrap_or_else(|| panic!("{}: {part}.{output}", label(row)));
                assert!(v.is_finite() && v >= 0.0, "{}: {part}.{output} = {v}", label(row));
            }
        }
        let adapted = row["model"].as_str().unwrap().starts_with("adapted");
        let taken = row["versions_taken"].as_u64().unwrap();
        assert_eq!(adapted, taken > 0, "{}: {taken} versions taken", label(row));
        assert!(row["violations"].as_u64().is_some(), "{}", label(row));
    }
    // The figures: every one a PNG.
    let pngs = listing(&figures);
    assert!(!pngs.is_empty() && pngs.iter().all(|n| n.ends_with(".png")), "{pngs:?}");
    for name in &pngs {
        let bytes = std::fs::read(figures.join(name)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
    }
}

#[test]
fn control_refuses_a_bad_scenario_naming_the_file_and_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = short_tank_control(dir.path());
    let text = std::fs::read_to_string(&scenario)
        .unwrap()
        .replace("warmup_s = 100.0", "warmup_s = 100.0\nhorizn = 3");
    std::fs::write(&scenario, text).unwrap();
    let figures = dir.path().join("figures");
    let run = lifelong(&[
        "control",
        "--system",
        "quadtank",
        "--scenario",
        scenario.to_str().unwrap(),
        "--figures",
        figures.to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("tank-control.toml") && err.contains("horizn"), "{err}");
    assert!(!figures.exists() || listing(&figures).is_empty(), "figures written for a refused scenario");
}
