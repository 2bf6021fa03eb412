//! `lifelong sweep --suite DIR`: every scenario of a directory, each scored with the default
//! adapter setting, the paper's and any other asked for. One scenario is the paper's choice;
//! a setting is right for real plants only if it helps on every drift of the suite, noise
//! included, and never harms a plant that does not drift.

use crate::eval::read_model;
use crate::plants::{shipped_model, simulated_system};
use crate::simulate::{read_scenario, read_toml};
use crate::sweep::SweepArgs;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use lifelong::adaptation::AdapterConfig;
use lifelong::experiment::{SuitePlant, SuiteRow, SuiteSetting};
use lifelong::model_file::ModelFile;
use lifelong::plant::System;
use lifelong::scenario::Scenario;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Serialize)]
struct SuiteReport {
    model: String,
    rows: Vec<SuiteRow>,
}

/// The scenario files of `dir`, sorted by name.
fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    let mut files = Vec::new();
    for entry in entries {
        let path = entry.with_context(|| format!("cannot read {}", dir.display()))?.path();
        if path.extension().is_some_and(|e| e == "toml") {
            files.push(path);
        }
    }
    files.sort();
    if files.is_empty() {
        bail!("{}: no scenario files (*.toml)", dir.display());
    }
    Ok(files)
}

/// A file's name without its extension.
fn stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// The settings scored: the default, the paper's, then each file asked for.
fn settings(files: &[PathBuf]) -> Result<Vec<SuiteSetting>> {
    let mut settings = SuiteSetting::standard();
    for path in files {
        let config: AdapterConfig = read_toml(path)?;
        config.validate().with_context(|| format!("{}: invalid settings", path.display()))?;
        settings.push(SuiteSetting { label: stem(path), config });
    }
    Ok(settings)
}

pub fn run_suite(args: &SweepArgs, file: &ModelFile, dir: &Path) -> Result<()> {
    // Every file is read and checked before the first run.
    let scenarios: Vec<(String, Scenario)> = scenario_files(dir)?
        .iter()
        .map(|path| Ok((stem(path), read_scenario(path)?)))
        .collect::<Result<_>>()?;
    let settings = settings(&args.settings)?;
    // Each plant's model: the one asked for for its own plant, the shipped LSTM for the others.
    let own = simulated_system(file)?;
    let mut models: HashMap<System, SuitePlant> = HashMap::new();
    models.insert(own, SuitePlant::new(file.clone(), None));
    for system in scenarios.iter().map(|(_, s)| s.system) {
        if let std::collections::hash_map::Entry::Vacant(slot) = models.entry(system) {
            let path = shipped_model(system, "lstm");
            let file = read_model(&path).with_context(|| format!("the {system} scenarios need a model"))?;
            slot.insert(SuitePlant::new(file, Some(path.display().to_string())));
        }
    }
    let runs = seeded(&scenarios, &args.seeds);
    let bar = ProgressBar::new(runs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>8} {pos}/{len} [{elapsed_precise}] {wide_bar} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix("suite");
    let mut rows = Vec::new();
    for (name, seed, scenario) in &runs {
        let label = seed.map_or_else(|| name.clone(), |seed| format!("{name}, seed {seed}"));
        bar.set_message(label.clone());
        let plant = &models[&scenario.system];
        let scored = plant.score(name, scenario, &settings).with_context(|| label.clone())?;
        rows.extend(scored.into_iter().map(|row| SuiteRow { seed: *seed, ..row }));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let report = SuiteReport { model: args.model_path().display().to_string(), rows };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_table(&report);
        if !args.seeds.is_empty() {
            let still: Vec<&str> =
                scenarios.iter().filter(|(_, s)| s.drift.is_empty()).map(|(name, _)| name.as_str()).collect();
            print_worst_seeds(&report, &still);
        }
    }
    Ok(())
}

/// The runs: each scenario with its own seed, or once per seed of `seeds` (then labelled so).
fn seeded(scenarios: &[(String, Scenario)], seeds: &[u64]) -> Vec<(String, Option<u64>, Scenario)> {
    if seeds.is_empty() {
        return scenarios.iter().map(|(name, s)| (name.clone(), None, s.clone())).collect();
    }
    let mut runs = Vec::new();
    for (name, scenario) in scenarios {
        for &seed in seeds {
            runs.push((name.clone(), Some(seed), Scenario { seed, ..scenario.clone() }));
        }
    }
    runs
}

fn print_table(report: &SuiteReport) {
    println!("Scenario suite ({}): average MSE [1e-5] against the noise-free plant", report.model);
    println!(
        "| scenario | setting | before drift | after, unadapted | after, adapted | reduction | × before | solve median [ms] | harm ratio (at) | accepted |"
    );
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for row in &report.rows {
        let s = &row.score;
        let scenario =
            row.seed.map_or_else(|| row.scenario.clone(), |seed| format!("{} (seed {seed})", row.scenario));
        println!(
            "| {scenario} | {} | {:.2} | {:.2} | {:.2} | {:.1} % | {:.2} | {:.3} | {:.2} ({:.0} s) | {}/{} |",
            row.setting,
            s.unadapted_before.avg * 1e5,
            s.unadapted_after.avg * 1e5,
            s.adapted_after.avg * 1e5,
            s.reduction * 100.0,
            s.ratio_to_before,
            s.solve_ms_median,
            s.harm_ratio,
            s.harm_at_s,
            s.accepted,
            s.updates
        );
    }
}

/// Each scenario and setting at its worst seed: for a drift the lowest reduction, the highest
/// ratio to the before-drift error and the seeds that reach 95 %; for a plant that does not
/// drift (`still`) the highest adapted over unadapted error at the end; for both the highest
/// harm ratio.
fn print_worst_seeds(report: &SuiteReport, still: &[&str]) {
    let mut groups: Vec<(&str, &str, Vec<&SuiteRow>)> = Vec::new();
    for row in &report.rows {
        match groups.iter_mut().find(|(s, t, _)| *s == row.scenario && *t == row.setting) {
            Some((_, _, rows)) => rows.push(row),
            None => groups.push((&row.scenario, &row.setting, vec![row])),
        }
    }
    let most =
        |rows: &[&SuiteRow], f: fn(&SuiteRow) -> f64| rows.iter().map(|r| f(r)).fold(f64::MIN, f64::max);
    println!();
    println!("Worst seed of each scenario and setting");
    println!("| scenario | setting | seeds | worst reduction, or adapted / unadapted at the end | worst × before | seeds at 95 % | worst harm ratio |");
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: |");
    for (scenario, setting, rows) in groups {
        let harm = most(&rows, |r| r.score.harm_ratio);
        if still.contains(&scenario) {
            let end = most(&rows, |r| r.score.adapted_after.avg / r.score.unadapted_after.avg);
            println!("| {scenario} | {setting} | {} | {end:.2} × | | | {harm:.2} |", rows.len());
        } else {
            let reduction = -most(&rows, |r| -r.score.reduction);
            let ratio = most(&rows, |r| r.score.ratio_to_before);
            let met = rows.iter().filter(|r| r.score.reduction >= 0.95).count();
            println!(
                "| {scenario} | {setting} | {} | {:.1} % | {ratio:.2} | {met}/{} | {harm:.2} |",
                rows.len(),
                reduction * 100.0,
                rows.len()
            );
        }
    }
}
