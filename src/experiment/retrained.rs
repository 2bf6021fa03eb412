//! The retrained baseline of a scenario: an LSTM trained from scratch, with the default recipe
//! (`lifelong train --model lstm` on the benchmark dataset of the model's data seed), on the
//! plant at the scenario's end parameters. It is what adapting could reach at best, so an
//! adapted model is scored as a ratio to it. A model retrained on one drift is wrong for any
//! other: each scenario's end parameters need their own, and training takes minutes, so a
//! recipe names everything the model depends on and a key a cache can keep it under.

use crate::data::{generate_dataset, DatasetConfig, Split};
use crate::evaluation::to_series;
use crate::model_file::{ModelFile, Provenance, MODEL_FORMAT_VERSION};
use crate::models::{AnyModel, Family, ModelConfig, ModelError};
use crate::plant::{PlantParameters, System};
use crate::scenario::Scenario;
use crate::training::{split_validation, train, Observer, TrainingConfig, TrainingError};
use serde::Serialize;

/// Why a retrained model could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RetrainError {
    /// Training failed or refused its settings.
    #[error("training: {0}")]
    Training(#[from] TrainingError),
    /// The model could not be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The recipe could not be written down.
    #[error("the recipe cannot be written: {0}")]
    Description(String),
}

/// Everything a retrained model depends on: the plant and its parameters, the seed of the
/// benchmark dataset it is trained on, the model's sizes and the training settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RetrainRecipe {
    /// The plant.
    pub system: System,
    /// Its parameters, held for every training sequence.
    pub parameters: PlantParameters,
    /// The seed of the benchmark dataset's excitation.
    pub data_seed: u64,
    /// The model's family and sizes.
    pub model: ModelConfig,
    /// The training settings.
    pub training: TrainingConfig,
}

impl RetrainRecipe {
    /// The default LSTM trained with `training` on `scenario`'s plant at its end parameters
    /// (its parameters and every drift's final value), on the dataset of seed `data_seed`.
    pub fn for_scenario(scenario: &Scenario, data_seed: u64, training: TrainingConfig) -> Self {
        Self {
            system: scenario.system,
            parameters: scenario.final_parameters(),
            data_seed,
            model: ModelConfig::default_for(Family::Lstm),
            training,
        }
    }

    /// The recipe as one line of JSON, the same for the same recipe on any machine.
    ///
    /// # Errors
    /// [`RetrainError::Description`] if a value cannot be written (not for finite numbers).
    pub fn description(&self) -> Result<String, RetrainError> {
        serde_json::to_string(self).map_err(|e| RetrainError::Description(e.to_string()))
    }

    /// A name for the model of this recipe: the plant's and a 64-bit FNV-1a hash of the
    /// description, e.g. `reactor2-3f2a…`. Two recipes that differ in anything get different
    /// names, unless they collide, which a cache tells by comparing descriptions.
    ///
    /// # Errors
    /// [`RetrainError::Description`] as [`Self::description`].
    pub fn key(&self) -> Result<String, RetrainError> {
        Ok(format!("{}-{:016x}", self.system, fnv1a(self.description()?.as_bytes())))
    }

    /// The benchmark dataset's settings with every sequence of the training plant at the
    /// recipe's parameters; only the training split is simulated (each split has its own
    /// random stream, so the training split is the one `lifelong dataset --set` writes).
    pub fn dataset(&self) -> DatasetConfig {
        let benchmark = DatasetConfig::benchmark(self.system, self.data_seed);
        let counts = [benchmark.counts[Split::Train as usize], 0, 0];
        DatasetConfig { counts, nominal: self.parameters, ..benchmark }
    }

    /// Trains the recipe's model as `lifelong train` does on its dataset: the last
    /// `validation_fraction` of the training sequences held out for early stopping, progress
    /// reported to `observer` (which may stop it early; the best model so far is returned).
    ///
    /// # Errors
    /// [`RetrainError`] if the settings are refused or training fails.
    pub fn train(&self, observer: &mut dyn Observer) -> Result<ModelFile, RetrainError> {
        let dataset = generate_dataset(&self.dataset());
        let normalisation = dataset.manifest.normalisation.clone();
        let series =
            dataset.sequences[Split::Train as usize].iter().map(|s| to_series(s, &normalisation)).collect();
        let (training, validation) = split_validation(series, self.training.validation_fraction);
        let signals = dataset.manifest.signals.clone();
        let mut model =
            AnyModel::new(self.model.clone(), signals.n_inputs(), signals.n_outputs(), self.training.seed)?;
        let outcome = train(&mut model, &training, &validation, &self.training, observer)?;
        let training_settings =
            serde_json::to_value(&self.training).map_err(|e| RetrainError::Description(e.to_string()))?;
        Ok(ModelFile {
            format_version: MODEL_FORMAT_VERSION,
            signals,
            model,
            normalisation,
            provenance: Provenance {
                program: format!("lifelong {}", env!("CARGO_PKG_VERSION")),
                data_seed: self.data_seed,
                training_sequences: training.len(),
                validation_sequences: validation.len(),
                training: training_settings,
                outcome,
            },
        })
    }
}

/// The 64-bit FNV-1a hash: short, stable across versions and platforms, and enough to tell
/// recipes apart in a cache that checks the description too.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &b| (hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::RecurrentModel;
    use crate::plant::NamedParameters;
    use crate::training::Silent;

    fn scenario(text: &str) -> Scenario {
        toml::from_str::<Scenario>(text).unwrap().validate().unwrap()
    }

    #[test]
    fn the_recipe_is_of_the_end_parameters_and_its_key_tells_recipes_apart() {
        let ka =
            "[[drift]]\nparameter = \"kA\"\nshape = \"ramp\"\nt_start = 100.0\nt_end = 200.0\nto = 0.326\n";
        let recipe = RetrainRecipe::for_scenario(&scenario(ka), 1, TrainingConfig::default());
        assert_eq!(recipe.parameters.get_named("kA"), Some(0.326));
        // The paper's drift ends at the benchmark's drifted plant, the shipped retrained model's.
        assert_eq!(recipe.parameters, System::Reactor2.drifted());
        let kb =
            RetrainRecipe::for_scenario(&scenario(&ka.replace("kA", "kB")), 1, TrainingConfig::default());
        let seed = RetrainRecipe { data_seed: 2, ..recipe.clone() };
        let short =
            RetrainRecipe { training: TrainingConfig { epochs: 1, ..Default::default() }, ..recipe.clone() };
        let keys: Vec<String> = [&recipe, &kb, &seed, &short].iter().map(|r| r.key().unwrap()).collect();
        assert!(keys[0].starts_with("reactor2-") && keys[0].len() == "reactor2-".len() + 16);
        for (i, a) in keys.iter().enumerate() {
            assert!(keys[i + 1..].iter().all(|b| a != b), "{keys:?}");
        }
        assert_eq!(recipe.key().unwrap(), recipe.clone().key().unwrap());
        // The training split is the benchmark's, simulated at the end parameters.
        let data = recipe.dataset();
        assert_eq!((data.counts, data.nominal), ([100, 0, 0], recipe.parameters));
    }

    #[test]
    fn a_tiny_budget_trains_a_model_of_the_plant_at_its_end() {
        let training = TrainingConfig { epochs: 1, polish_iterations: 0, ..Default::default() };
        let recipe = RetrainRecipe::for_scenario(&Scenario::paper(), 1, training);
        let file = recipe.train(&mut Silent).unwrap();
        assert_eq!(file.model.n_params(), 724);
        assert_eq!((file.provenance.training_sequences, file.provenance.validation_sequences), (90, 10));
        assert_eq!(file.provenance.outcome.epochs, 1);
        assert!(file.provenance.outcome.validation_loss.is_finite());
        // Deterministic: the same recipe, the same weights.
        assert_eq!(recipe.train(&mut Silent).unwrap().model.params(), file.model.params());
    }
}
