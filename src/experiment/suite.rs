//! The scenario suite: every scenario of a directory, each scored with the default adapter
//! setting, the paper's and any other asked for. One scenario is the paper's choice; a setting
//! is right for real plants only if it helps on every drift of the suite, noise included, and
//! never harms a plant that does not drift.

use super::samples::scenario_samples;
use super::scoring::{score_scenario, ScenarioScore, ScenarioValidation, ScoringError};
use crate::adaptation::AdapterConfig;
use crate::data::{generate_dataset, DatasetConfig, Normalisation};
use crate::model_file::ModelFile;
use crate::plant::System;
use crate::scenario::Scenario;
use serde::Serialize;

/// One scenario and setting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteRow {
    /// The scenario's name (its file name, without `.toml`).
    pub scenario: String,
    /// The seed its excitation and noise were drawn with, when the suite ran several
    /// (`None`: the scenario file's own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The model adapted, when it is not the report's: the shipped model of the scenario's
    /// plant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// The setting's label: `default`, `paper` or a settings file's name.
    pub setting: String,
    /// The retrained model compared with, when there is one: its file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub retrained_model: Option<String>,
    /// How the setting did.
    #[serde(flatten)]
    pub score: ScenarioScore,
}

/// An adapter setting of the suite and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteSetting {
    /// The label of its rows.
    pub label: String,
    /// The settings.
    pub config: AdapterConfig,
}

impl SuiteSetting {
    /// The settings every suite scores first: the adapter's default, then the paper's.
    pub fn standard() -> Vec<Self> {
        vec![
            Self { label: "default".into(), config: AdapterConfig::default() },
            Self { label: "paper".into(), config: AdapterConfig::paper() },
        ]
    }
}

/// A plant's model and the measure of its dataset, regenerated from the model's data seed.
#[derive(Debug, Clone)]
pub struct SuitePlant {
    file: ModelFile,
    /// Its name in the rows, when it is not the report's model.
    label: Option<String>,
    data: DatasetConfig,
    measure: Normalisation,
    washout: usize,
}

impl SuitePlant {
    /// `file`'s plant, named `label` in the rows (`None` for the report's own model).
    pub fn new(file: ModelFile, label: Option<String>) -> Self {
        let system = file.signals.name.parse::<System>().unwrap_or_default();
        let data = DatasetConfig::benchmark(system, file.provenance.data_seed);
        let dataset = generate_dataset(&data);
        let (measure, washout) = (dataset.manifest.normalisation, dataset.manifest.washout_samples);
        Self { file, label, data, measure, washout }
    }

    /// The model adapted.
    pub fn file(&self) -> &ModelFile {
        &self.file
    }

    /// The rows of `scenario`, named `name`, one per setting in order, each compared with
    /// `retrained` too if given (a model trained on the plant at the scenario's end).
    ///
    /// # Errors
    /// [`ScoringError`] if a setting is invalid or a model cannot run.
    pub fn score(
        &self,
        name: &str,
        scenario: &Scenario,
        settings: &[SuiteSetting],
        retrained: Option<&ModelFile>,
    ) -> Result<Vec<SuiteRow>, ScoringError> {
        let validation = ScenarioValidation::new(scenario, &self.data, &self.measure, self.washout);
        let samples = scenario_samples(scenario);
        let configs: Vec<AdapterConfig> = settings.iter().map(|s| s.config.clone()).collect();
        let scores = score_scenario(&self.file, &configs, &samples, &validation, retrained)?;
        Ok(settings
            .iter()
            .zip(scores)
            .map(|(setting, (score, _))| SuiteRow {
                scenario: name.to_string(),
                seed: None,
                model: self.label.clone(),
                setting: setting.label.clone(),
                retrained_model: None,
                score,
            })
            .collect())
    }
}
