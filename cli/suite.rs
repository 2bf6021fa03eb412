//! `lifelong sweep --suite DIR`: every scenario of a directory, each scored with the default
//! adapter setting, the paper's and any other asked for. One scenario is the paper's choice;
//! a setting is right for real plants only if it helps on every drift of the suite, noise
//! included, and never harms a plant that does not drift.

use crate::eval::read_model;
use crate::plants::{shipped_model, simulated_system};
use crate::retrained::Retrained;
use crate::simulate::{read_scenario, read_toml};
use crate::suite_tables::{print_setting_summaries, print_table, print_worst_seeds};
use crate::sweep::SweepArgs;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use lifelong::adaptation::AdapterConfig;
use lifelong::experiment::{ScenarioKind, SuitePlant, SuiteRow, SuiteSetting};
use lifelong::model_file::ModelFile;
use lifelong::plant::System;
use lifelong::scenario::Scenario;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Serialize)]
pub(crate) struct SuiteReport {
    pub(crate) model: String,
    pub(crate) rows: Vec<SuiteRow>,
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
    // Each scenario's retrained model, trained now if the cache lacks it, before the first run.
    let mut cache = args.retrained_cache()?;
    let mut retrained: HashMap<String, Retrained> = HashMap::new();
    if !args.no_retrained {
        for (name, scenario) in &scenarios {
            let data_seed = models[&scenario.system].file().provenance.data_seed;
            let model =
                cache.model(scenario, data_seed).with_context(|| format!("{name}: retrained model"))?;
            retrained.insert(name.clone(), model);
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
        let baseline = retrained.get(name);
        let scored = plant
            .score(name, scenario, &settings, baseline.map(|r| &r.file))
            .with_context(|| label.clone())?;
        let retrained_model = baseline.map(|r| r.path.display().to_string());
        rows.extend(scored.into_iter().map(|row| SuiteRow {
            seed: *seed,
            retrained_model: retrained_model.clone(),
            ..row
        }));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let report = SuiteReport { model: args.model_path().display().to_string(), rows };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let kinds: Vec<ScenarioKind> = scenarios
            .iter()
            .map(|(name, s)| ScenarioKind {
                name: name.clone(),
                system: s.system,
                drifts: !s.drift.is_empty(),
            })
            .collect();
        print_table(&report);
        if !args.seeds.is_empty() {
            print_worst_seeds(&report, &kinds);
        }
        print_setting_summaries(&report, &kinds);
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
