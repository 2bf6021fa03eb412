//! The sweep's drift experiment, set up once for a model and a scenario: the model's dataset
//! regenerated from its data seed, the scenario's validation sequences, its samples and the
//! interval over which the adapter updates. Every row, forgetting run and stationary run of
//! the sweep is made from it.

use super::error::SweepError;
use super::row::{prior_label, SweepRow};
use super::run::{run_adaptation, AdaptationRun};
use super::samples::scenario_samples;
use super::scoring::{EndRatios, ScenarioValidation};
use super::settings::RowSettings;
use super::tracking::{track, TrackedRun, Tracking};
use crate::adaptation::{AdapterConfig, PriorWeighting, Sample, SettingsError, WindowLoss};
use crate::data::{generate_dataset, DatasetConfig, OutputErrors, Sequence};
use crate::evaluation::evaluate;
use crate::model_file::ModelFile;
use crate::models::ModelError;
use crate::plant::System;
use crate::scenario::Scenario;
use serde::Serialize;

/// Table II: the unadapted model before the drift and after it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unadapted {
    /// On the test inputs, the plant at t = 0.
    pub before: OutputErrors,
    /// On the drift inputs, the plant at the scenario's end.
    pub after: OutputErrors,
}

/// The tracking figure's times: from 90 s, before the paper's drift starts, to the scenario's
/// end, every 2.5 s.
const FIGURE_TRACKING_FROM_S: f64 = 90.0;
const FIGURE_TRACKING_EVERY_S: f64 = 2.5;

/// A model and a scenario, ready to be adapted with any setting; see the module documentation.
#[derive(Debug, Clone)]
pub struct DriftExperiment<'a> {
    file: &'a ModelFile,
    system: System,
    scenario: Scenario,
    /// The model's dataset settings (the benchmark's of its plant, its data seed).
    data: DatasetConfig,
    validation: ScenarioValidation,
    samples: Vec<Sample>,
    adapt_between_s: [f64; 2],
    settings: RowSettings,
    unadapted: Unadapted,
    /// The retrained model's error after the drift, which the rows are compared with.
    retrained: Option<OutputErrors>,
}

impl<'a> DriftExperiment<'a> {
    /// `file`, a model of `system`, on `scenario`, updating over the scenario's interval or
    /// until `adapt_until` (s); every row made with `settings`. For the paper's scenario the
    /// validation sequences are the dataset's test and drift splits.
    ///
    /// # Errors
    /// [`SweepError::OtherPlant`] if the scenario runs another plant; [`SweepError::Model`] if
    /// the model cannot run on its data.
    pub fn new(
        file: &'a ModelFile,
        system: System,
        scenario: Scenario,
        adapt_until: Option<f64>,
        settings: RowSettings,
    ) -> Result<Self, SweepError> {
        let data = DatasetConfig::benchmark(system, file.provenance.data_seed);
        let dataset = generate_dataset(&data);
        let measure = &dataset.manifest.normalisation;
        let washout = dataset.manifest.washout_samples;
        if scenario.system != system {
            return Err(SweepError::OtherPlant { scenario: scenario.system, model: system });
        }
        let validation = ScenarioValidation::new(&scenario, &data, measure, washout);
        let [from, until] = validation.adapt_between_s;
        let adapt_between_s = [from, adapt_until.unwrap_or(until)];
        let samples = scenario_samples(&scenario);
        let [before, after] = validation.errors(file)?;
        let unadapted = Unadapted { before, after };
        Ok(Self {
            file,
            system,
            scenario,
            data,
            validation,
            samples,
            adapt_between_s,
            settings,
            unadapted,
            retrained: None,
        })
    }

    /// The experiment with `retrained` (a model trained from scratch on the plant at the
    /// scenario's end) as the baseline every row is compared with.
    ///
    /// # Errors
    /// [`ModelError`] if the model cannot run on the data.
    pub fn with_retrained(self, retrained: &ModelFile) -> Result<Self, ModelError> {
        let retrained = Some(self.after_drift(retrained)?);
        Ok(Self { retrained, ..self })
    }

    /// The retrained model's error after the drift, if there is one.
    pub fn retrained(&self) -> Option<&OutputErrors> {
        self.retrained.as_ref()
    }

    /// The model adapted.
    pub fn file(&self) -> &ModelFile {
        self.file
    }

    /// The plant of the model and the scenario.
    pub fn system(&self) -> System {
        self.system
    }

    /// The scenario run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The sequences every adapted model is scored on: the drift inputs on the plant at the
    /// scenario's end.
    pub fn drift_sequences(&self) -> &[Sequence] {
        &self.validation.after
    }

    /// The scenario's samples, as its simulator publishes them.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The interval over which the adapter updates (s).
    pub fn adapt_between_s(&self) -> [f64; 2] {
        self.adapt_between_s
    }

    /// Table II.
    ///
    /// # Errors
    /// [`ModelError`] if the model cannot run on the data.
    pub fn unadapted(&self) -> Result<Unadapted, ModelError> {
        Ok(self.unadapted.clone())
    }

    /// `file`'s error on the drift-validation sequences.
    ///
    /// # Errors
    /// [`ModelError`] if the model cannot run on the data.
    pub fn after_drift(&self, file: &ModelFile) -> Result<OutputErrors, ModelError> {
        evaluate(file, &self.validation.after, &self.validation.measure, self.validation.washout)
    }

    /// The settings of the row (`mu`, `n`, `prior`, `loss`).
    pub fn config(&self, mu: f64, n: usize, prior: PriorWeighting, loss: WindowLoss) -> AdapterConfig {
        self.settings.config(mu, n, prior, loss)
    }

    /// The model adapted with `config` on `samples` (the scenario's, or others of the same
    /// plant) over the experiment's interval.
    ///
    /// # Errors
    /// [`SettingsError`] if the settings are invalid.
    pub fn adapt(&self, samples: &[Sample], config: &AdapterConfig) -> Result<AdaptationRun, SettingsError> {
        let [from, until] = self.adapt_between_s;
        run_adaptation(self.file, config, samples, from, until)
    }

    /// The row of (`mu`, `n`, `prior`, `loss`), labelled by its prior, and its run.
    ///
    /// # Errors
    /// [`SweepError`] if the settings are invalid or the model cannot run.
    pub fn row(
        &self,
        mu: f64,
        n: usize,
        prior: PriorWeighting,
        loss: WindowLoss,
    ) -> Result<(SweepRow, AdaptationRun), SweepError> {
        let label = prior_label(&prior);
        self.scored(label, self.config(mu, n, prior, loss))
    }

    /// The row of `config` run on the scenario's samples, labelled `label`, and its run; its
    /// error at the drift's end and the run's end over the before-drift error and the retrained
    /// model's.
    ///
    /// # Errors
    /// [`SweepError`] if the settings are invalid or the model cannot run.
    pub fn scored(
        &self,
        label: &'static str,
        config: AdapterConfig,
    ) -> Result<(SweepRow, AdaptationRun), SweepError> {
        let run = self.adapt(&self.samples, &config)?;
        let mse = self.after_drift(&run.adapted)?;
        let before = &self.unadapted.before;
        let at_drift_end = self.validation.at_drift_end(self.file, &run, &mse)?;
        let drift_end_s = self.validation.drift_end_s;
        let ends = EndRatios::new(drift_end_s, at_drift_end, &mse, before, self.retrained.as_ref());
        let ratio_to_before = Some(mse.avg / before.avg);
        let row = SweepRow { ratio_to_before, ends: Some(ends), ..SweepRow::new(label, config, &run, mse) };
        Ok((row, run))
    }

    /// The error of the unadapted model and of each run's weights in force, from 90 s to the
    /// scenario's end every 2.5 s, against the plant as it is at each time.
    ///
    /// # Errors
    /// [`ModelError`] if a run's weights do not fit the model.
    pub fn tracking(&self, runs: &[TrackedRun]) -> Result<Tracking, ModelError> {
        track(
            self.file,
            runs,
            &self.scenario.plant(),
            &self.data,
            &self.validation.measure,
            self.validation.washout,
            [FIGURE_TRACKING_FROM_S, self.scenario.duration_s, FIGURE_TRACKING_EVERY_S],
        )
    }

    /// The validation's sequences before and after the drift, for the stationary plants.
    pub(super) fn validation(&self) -> &ScenarioValidation {
        &self.validation
    }
}
