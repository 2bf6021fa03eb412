//! The retrained baselines of `lifelong sweep`: for each scenario an LSTM trained from scratch
//! on the plant at its end parameters ([`RetrainRecipe`]), kept in a cache directory under its
//! recipe's key. Training takes minutes, so a model is trained on first use, with a progress
//! bar, and read back after; a suite whose scenarios end at the same plant trains it once.

use crate::eval::read_model;
use crate::files::{read_text, write_atomic};
use crate::train::{training_bar, Bar};
use anyhow::{bail, Context, Result};
use lifelong::experiment::RetrainRecipe;
use lifelong::model_file::ModelFile;
use lifelong::plant::NamedParameters;
use lifelong::scenario::Scenario;
use lifelong::training::TrainingConfig;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// The cache directory when none is given (`data/` is not versioned).
pub(crate) const DEFAULT_CACHE: &str = "data/retrained";

/// A retrained model and the file it is kept in.
#[derive(Debug, Clone)]
pub(crate) struct Retrained {
    pub(crate) path: PathBuf,
    pub(crate) file: ModelFile,
}

/// Retrained models by recipe, in a directory: `KEY.json` the model, `KEY.recipe.json` the
/// recipe it was trained with, which is checked on every read.
pub(crate) struct RetrainedCache {
    dir: PathBuf,
    training: TrainingConfig,
    /// The models already read or trained by this command, by key.
    loaded: HashMap<String, Retrained>,
}

impl RetrainedCache {
    /// The cache in `dir`, training with `training`.
    pub(crate) fn new(dir: &Path, training: TrainingConfig) -> Self {
        Self { dir: dir.to_path_buf(), training, loaded: HashMap::new() }
    }

    /// The retrained model of `scenario` for a model whose dataset has the seed `data_seed`:
    /// read from the cache, or trained and written to it.
    pub(crate) fn model(&mut self, scenario: &Scenario, data_seed: u64) -> Result<Retrained> {
        let recipe = RetrainRecipe::for_scenario(scenario, data_seed, self.training.clone());
        let key = recipe.key()?;
        if let Some(retrained) = self.loaded.get(&key) {
            return Ok(retrained.clone());
        }
        let description = recipe.description()?;
        let path = self.dir.join(format!("{key}.json"));
        let recipe_path = self.dir.join(format!("{key}.recipe.json"));
        let file = if path.exists() {
            let written = read_text(&recipe_path)?;
            if written.trim_end() != description {
                bail!(
                    "{} holds another recipe than {}'s under the same key; delete both files to retrain",
                    recipe_path.display(),
                    scenario.name
                );
            }
            read_model(&path)?
        } else {
            train(&recipe, scenario, &path, &recipe_path, &description)?
        };
        let retrained = Retrained { path, file };
        self.loaded.insert(key, retrained.clone());
        Ok(retrained)
    }
}

/// Trains `recipe` with a progress bar and writes it, its recipe first, so that a model file
/// in the cache is always complete and always has its recipe.
fn train(
    recipe: &RetrainRecipe,
    scenario: &Scenario,
    path: &Path,
    recipe_path: &Path,
    description: &str,
) -> Result<ModelFile> {
    let end: Vec<String> = scenario
        .drift
        .iter()
        .map(|c| {
            format!("{} = {}", c.parameter, recipe.parameters.get_named(&c.parameter).unwrap_or(f64::NAN))
        })
        .collect();
    let plant = if end.is_empty() { "its plant, which does not drift".into() } else { end.join(", ") };
    eprintln!("training the retrained LSTM of {} ({plant}) into {}", scenario.name, path.display());
    let start = Instant::now();
    let mut bar = Bar {
        bar: Some(training_bar(recipe.training.epochs)),
        interrupted: Arc::new(AtomicBool::new(false)),
    };
    let file = recipe.train(&mut bar).with_context(|| format!("retraining for {}", scenario.name))?;
    if let Some(bar) = &bar.bar {
        bar.finish_and_clear();
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    write_atomic(recipe_path, format!("{description}\n").as_bytes())?;
    write_atomic(path, file.to_json().as_bytes())?;
    let outcome = &file.provenance.outcome;
    eprintln!(
        "wrote {}: {} epochs + {} polish iterations in {:.1} s, validation {:.3e}",
        path.display(),
        outcome.epochs,
        outcome.polish_iterations,
        start.elapsed().as_secs_f64(),
        outcome.validation_loss
    );
    Ok(file)
}
