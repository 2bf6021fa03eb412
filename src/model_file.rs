//! The model file: a trained model with everything needed to use it on the plant (its
//! normalisation) and to know where it came from (data seed, training settings and results).
//!
//! JSON, one object: `format_version`, `signals` (the plant's inputs and outputs by name, unit
//! and range, and τ), `model` (family, sizes, Θ and, for the ESN, the fixed reservoir),
//! `normalisation`, `provenance`. Schema: `schemas/model.schema.json`. A file of version 1 has
//! no `signals`: it is a reactor 2 model, and loads as one.

use crate::data::Normalisation;
use crate::models::{AnyModel, ModelError, RecurrentModel};
use crate::signals::Signals;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Version of the model file format; bumped on any incompatible change.
pub const MODEL_FORMAT_VERSION: u32 = 2;

/// The oldest version still read: 1, reactor 2's models from before signal descriptions.
pub const OLDEST_MODEL_FORMAT_VERSION: u32 = 1;

/// Where a model came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Version of the program that trained it.
    pub program: String,
    /// Seed of the dataset it was trained on (`dataset.json`).
    pub data_seed: u64,
    /// Training sequences used (after holding out the validation part).
    pub training_sequences: usize,
    /// Validation sequences held out for early stopping.
    pub validation_sequences: usize,
    /// The training settings, as `lifelong train` wrote them (its `TrainingConfig`): data
    /// here, read by people and tools, so that a model file does not depend on the trainer.
    #[schemars(with = "serde_json::Map<String, serde_json::Value>")]
    pub training: serde_json::Value,
    /// How training went.
    pub outcome: TrainingOutcome,
}

/// Why training ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every epoch and polish iteration ran.
    Completed,
    /// The validation loss stopped improving.
    EarlyStopping,
    /// The polish could not decrease the loss any further.
    Converged,
    /// The wall-clock budget ran out.
    Budget,
    /// The observer asked to stop (Ctrl-C).
    Interrupted,
}

/// How training went: the result of `training::train`, kept in the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrainingOutcome {
    /// Adam epochs run.
    pub epochs: usize,
    /// L-BFGS iterations run.
    pub polish_iterations: usize,
    /// Training loss (full sequences, after the washout) of the kept weights.
    pub train_loss: f64,
    /// Validation loss of the kept weights.
    pub validation_loss: f64,
    /// Why it ended.
    pub stop_reason: StopReason,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// A model file's contents.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// [`MODEL_FORMAT_VERSION`].
    pub format_version: u32,
    /// The plant's signals, whose order the model's inputs and outputs follow. Absent in
    /// version 1: reactor 2's.
    #[serde(default = "Signals::reactor2")]
    pub signals: Signals,
    /// The network.
    #[schemars(with = "serde_json::Value")]
    pub model: AnyModel,
    /// Maps between plant units and the model's normalised signals.
    pub normalisation: Normalisation,
    /// Training provenance.
    pub provenance: Provenance,
}

/// Why a model file was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelFileError {
    /// Not JSON, truncated, or missing or unknown fields (line and column included).
    #[error("not a valid model file: {0}")]
    Format(String),
    /// Written by an incompatible version.
    #[error("model file format_version {found} is not supported (this version reads {OLDEST_MODEL_FORMAT_VERSION} to {MODEL_FORMAT_VERSION})")]
    Version {
        /// Version in the file.
        found: u32,
    },
    /// The model does not fit its signals or normalisation, or its own sizes.
    #[error("model does not match the plant: {0}")]
    Mismatch(String),
    /// The model itself is inconsistent.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl ModelFile {
    /// Parses and checks a model file.
    ///
    /// # Errors
    /// [`ModelFileError`] naming what is wrong.
    pub fn from_json(text: &str) -> Result<Self, ModelFileError> {
        // Read the version first, so a file from another version says so instead of failing on
        // some field it does not know.
        #[derive(Deserialize)]
        struct Version {
            format_version: u32,
        }
        let version: Version =
            serde_json::from_str(text).map_err(|e| ModelFileError::Format(e.to_string()))?;
        if !(OLDEST_MODEL_FORMAT_VERSION..=MODEL_FORMAT_VERSION).contains(&version.format_version) {
            return Err(ModelFileError::Version { found: version.format_version });
        }
        let mut file: ModelFile =
            serde_json::from_str(text).map_err(|e| ModelFileError::Format(e.to_string()))?;
        file.signals = file.signals.validate().map_err(|e| ModelFileError::Mismatch(e.to_string()))?;
        file.check()?;
        // Read, a file is of the current version: written again, it carries its signals.
        file.format_version = MODEL_FORMAT_VERSION;
        Ok(file)
    }

    /// The file's JSON text.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }

    fn check(&self) -> Result<(), ModelFileError> {
        let (n_u, n_y) = (self.signals.n_inputs(), self.signals.n_outputs());
        if self.model.n_inputs() != n_u || self.model.n_outputs() != n_y {
            return Err(ModelFileError::Mismatch(format!(
                "{} inputs and {} outputs, the signals ({}) have {n_u} and {n_y}",
                self.model.n_inputs(),
                self.model.n_outputs(),
                self.signals.name
            )));
        }
        let n = &self.normalisation;
        if n.input_min.len() != n_u || n.input_max.len() != n_u {
            return Err(ModelFileError::Mismatch(format!("normalisation needs {n_u} input ranges")));
        }
        if n.output_min.len() != n_y || n.output_max.len() != n_y {
            return Err(ModelFileError::Mismatch(format!("normalisation needs {n_y} output ranges")));
        }
        let ranges = n.input_min.iter().zip(&n.input_max).chain(n.output_min.iter().zip(&n.output_max));
        if ranges.clone().any(|(lo, hi)| !(lo.is_finite() && hi.is_finite() && lo < hi)) {
            return Err(ModelFileError::Mismatch(
                "normalisation ranges must be finite with min < max".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::ModelConfig;

    fn file(n_inputs: usize) -> ModelFile {
        let model =
            AnyModel::new(ModelConfig::default_for(crate::models::Family::Lstm), n_inputs, 4, 1).unwrap();
        ModelFile {
            format_version: MODEL_FORMAT_VERSION,
            signals: Signals::reactor2(),
            model,
            normalisation: Normalisation {
                input_min: vec![0.0; 6],
                input_max: vec![1.0; 6],
                output_min: vec![0.0; 4],
                output_max: vec![2.0; 4],
            },
            provenance: Provenance {
                program: "test".into(),
                data_seed: 1,
                training_sequences: 9,
                validation_sequences: 1,
                training: serde_json::json!({ "epochs": 1 }),
                outcome: TrainingOutcome {
                    epochs: 1,
                    polish_iterations: 0,
                    train_loss: 1.0,
                    validation_loss: 1.0,
                    stop_reason: StopReason::Completed,
                    seconds: 0.5,
                },
            },
        }
    }

    #[test]
    fn the_training_settings_write_back_as_they_were_read() {
        // They are data: read and written again, every shipped model file keeps every
        // setting and value (the keys come out in alphabetical order).
        let training_settings = |json: &str| {
            let value: serde_json::Value = serde_json::from_str(json).unwrap();
            value["provenance"]["training"].clone()
        };
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/models");
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "json") {
                let text = std::fs::read_to_string(&path).unwrap();
                let file = ModelFile::from_json(&text).unwrap();
                assert!(file.provenance.training.is_object(), "{}", path.display());
                assert_eq!(
                    training_settings(&file.to_json()),
                    training_settings(&text),
                    "{}",
                    path.display()
                );
            }
        }
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let f = file(6);
        let back = ModelFile::from_json(&f.to_json()).unwrap();
        assert_eq!(back.model.params(), f.model.params());
        assert_eq!(back.normalisation, f.normalisation);
        assert_eq!(back.provenance, f.provenance);
    }

    #[test]
    fn truncated_wrong_and_mismatched_files_are_refused() {
        let text = file(6).to_json();
        let truncated = &text[..text.len() / 2];
        assert!(matches!(ModelFile::from_json(truncated), Err(ModelFileError::Format(_))));
        let newer = text.replacen("\"format_version\": 2", "\"format_version\": 9", 1);
        assert!(matches!(ModelFile::from_json(&newer), Err(ModelFileError::Version { found: 9 })));
        assert!(matches!(ModelFile::from_json(&file(5).to_json()), Err(ModelFileError::Mismatch(_))));
        // One weight fewer than the LSTM's sizes call for.
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value["model"]["theta"].as_array_mut().unwrap().pop();
        let err = ModelFile::from_json(&value.to_string()).unwrap_err();
        assert!(matches!(err, ModelFileError::Format(_)), "{err}");
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value["normalisation"]["output_max"][0] = serde_json::json!(-5.0);
        assert!(matches!(ModelFile::from_json(&value.to_string()), Err(ModelFileError::Mismatch(_))));
        assert!(matches!(ModelFile::from_json("[]"), Err(ModelFileError::Format(_))));
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value["normalisation"]["input_min"].as_array_mut().unwrap().pop();
        assert!(matches!(ModelFile::from_json(&value.to_string()), Err(ModelFileError::Mismatch(_))));
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value["signals"]["tau"] = serde_json::json!(-1.0);
        assert!(matches!(ModelFile::from_json(&value.to_string()), Err(ModelFileError::Mismatch(_))));
    }

    #[test]
    fn a_version_1_file_is_a_reactor_2_model() {
        let mut value: serde_json::Value = serde_json::from_str(&file(6).to_json()).unwrap();
        value["format_version"] = serde_json::json!(1);
        value.as_object_mut().unwrap().remove("signals");
        let old = ModelFile::from_json(&value.to_string()).unwrap();
        assert_eq!(old.signals, Signals::reactor2());
        assert_eq!(old.format_version, MODEL_FORMAT_VERSION);
        assert!(old.to_json().contains("\"signals\""));
    }
}
