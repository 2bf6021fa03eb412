//! How an adapter is scored on a scenario: the model's error before the drift, after it
//! unadapted and after it adapted, and the harm ratio, the worst moment of the run for a model
//! that adapts against one that does not.
//!
//! The adapted model is scored at two times: the drift's end, where the paper scores (its
//! updates stop there), and the run's end, where a service that goes on adapting beside the
//! plant has got to. Each is given as a ratio to the error before the drift and, when there is
//! one, to the error of a model retrained from scratch on the plant at the run's end: the first
//! says how much of the model's accuracy the drift took, the second how far the adapted model is
//! from the best a new model of the drifted plant does.
//!
//! Every error is measured against the noise-free plant: the dataset's test inputs on the plant
//! of t = 0 (before the drift) and its drift inputs on the plant of the run's end (after it),
//! since what a user wants of the model is the plant, not the noise of one measurement. The
//! adapter itself is fed the scenario's samples, noise included, as its simulator publishes them.

use super::run::{run_adaptation, AdaptationRun};
use super::tracking::{track, weights_in_force, TrackedRun};
use crate::adaptation::{AdapterConfig, Sample, SettingsError};
use crate::data::{generate_dataset, DatasetConfig, Normalisation, OutputErrors, Sequence, Split};
use crate::evaluation::evaluate;
use crate::model_file::ModelFile;
use crate::models::{ModelError, RecurrentModel};
use crate::plant::SimulatedPlant;
use crate::scenario::Scenario;
use crate::stats::percentiles;
use serde::Serialize;

/// Seconds between two scored times of the tracking curve behind the harm ratio.
pub const TRACKING_EVERY_S: f64 = 5.0;

/// Why a scenario could not be scored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScoringError {
    /// The adapter refused its settings.
    #[error("adapter settings: {0}")]
    Settings(#[from] SettingsError),
    /// The model refused its weights or the data.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// The noise-free sequences a scenario is scored on, and the measure of the model's dataset.
#[derive(Debug, Clone)]
pub struct ScenarioValidation {
    /// The test split's inputs on the plant at t = 0.
    pub before: Vec<Sequence>,
    /// The drift split's inputs on the plant at the end of the run.
    pub after: Vec<Sequence>,
    /// The table's normalisation (the model's training set).
    pub measure: Normalisation,
    /// Samples discarded at the start of each sequence.
    pub washout: usize,
    /// Updates run for t in this interval (s).
    pub adapt_between_s: [f64; 2],
    /// When the drift counts as over (s) ([`Scenario::drift_end`]): the plant is the run's
    /// end's from then on, so the error there is measured on `after` too.
    pub drift_end_s: f64,
    data: DatasetConfig,
    plant: SimulatedPlant,
    duration_s: f64,
}

impl ScenarioValidation {
    /// The validation of `scenario` on the inputs of `data`, the model's dataset (its plants
    /// are replaced by the scenario's), measured with `measure`. For the paper's scenario and
    /// dataset, `before` and `after` are the dataset's test and drift splits, bit for bit.
    pub fn new(scenario: &Scenario, data: &DatasetConfig, measure: &Normalisation, washout: usize) -> Self {
        let plant = scenario.plant();
        let config = DatasetConfig {
            counts: [0, data.counts[Split::Test as usize], data.counts[Split::Drift as usize]],
            nominal: plant.parameters_at(0.0),
            drifted: scenario.final_parameters(),
            ..data.clone()
        };
        let [_, before, after] = generate_dataset(&config).sequences;
        Self {
            before,
            after,
            measure: measure.clone(),
            washout,
            adapt_between_s: scenario.adaptation_interval(),
            drift_end_s: scenario.drift_end(),
            data: config,
            plant,
            duration_s: scenario.duration_s,
        }
    }

    /// The model's error before the drift and after it.
    ///
    /// # Errors
    /// [`ModelError`] if the model cannot run on the data.
    pub fn errors(&self, file: &ModelFile) -> Result<[OutputErrors; 2], ModelError> {
        Ok([
            evaluate(file, &self.before, &self.measure, self.washout)?,
            evaluate(file, &self.after, &self.measure, self.washout)?,
        ])
    }

    /// `file`'s error on the sequences after the drift (`None` for no file): the retrained
    /// model's, which the adapted errors are compared with.
    ///
    /// # Errors
    /// [`ModelError`] if the model cannot run on the data.
    pub fn retrained(&self, file: Option<&ModelFile>) -> Result<Option<OutputErrors>, ModelError> {
        file.map(|file| evaluate(file, &self.after, &self.measure, self.washout)).transpose()
    }

    /// The error at the drift's end of `run`, an adaptation of `file`: that of the weights in
    /// force at [`Self::drift_end_s`] on the sequences after the drift. When no update came
    /// after that time, these are the run's last weights, whose error `at_run_end` is.
    ///
    /// # Errors
    /// [`ModelError`] if the run's weights do not fit the model.
    pub fn at_drift_end(
        &self,
        file: &ModelFile,
        run: &AdaptationRun,
        at_run_end: &OutputErrors,
    ) -> Result<OutputErrors, ModelError> {
        let sample_time = |k: usize| self.plant.sample_time(k);
        let last = run.updates.last().map_or(f64::NEG_INFINITY, |u| sample_time(u.seq_end as usize));
        if last <= self.drift_end_s {
            return Ok(at_run_end.clone());
        }
        let mut model = file.clone();
        if let Some(theta) = weights_in_force(&run.updates, self.drift_end_s, sample_time) {
            model.model.set_params(theta)?;
        }
        evaluate(&model, &self.after, &self.measure, self.washout)
    }
}

/// The adapted model at the drift's end and at the run's end, each over the unadapted error
/// before the drift and over the retrained model's error on the same sequences (the drift's
/// end and the run's end see the same plant, [`ScenarioValidation::drift_end_s`]). The ratio
/// to the before-drift error at the run's end is its row's `ratio_to_before`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EndRatios {
    /// When the drift counts as over (s).
    pub drift_end_s: f64,
    /// The weights in force at the drift's end, on the sequences after the drift.
    pub adapted_at_drift_end: OutputErrors,
    /// Their average error over the unadapted error before the drift.
    pub ratio_to_before_at_drift_end: f64,
    /// The run's last weights' average error over the retrained model's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_to_retrained: Option<f64>,
    /// The weights in force at the drift's end: their average error over the retrained
    /// model's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_to_retrained_at_drift_end: Option<f64>,
}

impl EndRatios {
    /// The ratios of a run whose error is `at_drift_end` at the drift's end (`drift_end_s`)
    /// and `at_run_end` at the run's end, against the unadapted error `before` the drift and
    /// the `retrained` model's.
    pub fn new(
        drift_end_s: f64,
        at_drift_end: OutputErrors,
        at_run_end: &OutputErrors,
        before: &OutputErrors,
        retrained: Option<&OutputErrors>,
    ) -> Self {
        Self {
            drift_end_s,
            ratio_to_before_at_drift_end: at_drift_end.avg / before.avg,
            ratio_to_retrained: retrained.map(|r| at_run_end.avg / r.avg),
            ratio_to_retrained_at_drift_end: retrained.map(|r| at_drift_end.avg / r.avg),
            adapted_at_drift_end: at_drift_end,
        }
    }
}

/// One adapter setting on one scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioScore {
    /// The unadapted model before the drift.
    pub unadapted_before: OutputErrors,
    /// The unadapted model after the drift.
    pub unadapted_after: OutputErrors,
    /// The adapted model (its last weights) after the drift.
    pub adapted_after: OutputErrors,
    /// 1 − adapted / unadapted average error after the drift.
    pub reduction: f64,
    /// Adapted error after the drift over the unadapted error before it.
    pub ratio_to_before: f64,
    /// Median window solve (ms).
    pub solve_ms_median: f64,
    /// 99th percentile of the window solves (ms).
    pub solve_ms_p99: f64,
    /// Windows solved.
    pub updates: usize,
    /// Updates put in force.
    pub accepted: usize,
    /// The largest, over the tracking curve's times (every [`TRACKING_EVERY_S`] over the run),
    /// of the adapted model's error over the unadapted model's, both against the plant of
    /// that moment; 1 for a run that never does worse than not adapting.
    pub harm_ratio: f64,
    /// When the harm ratio was reached (s).
    pub harm_at_s: f64,
    /// The retrained model after the drift, when the scenario has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub retrained_after: Option<OutputErrors>,
    /// The adapted model at the drift's end and at the run's end, as ratios.
    #[serde(flatten)]
    pub ends: EndRatios,
}

/// Runs an adapter with each of `configs` on `samples` (the scenario's, updates over the
/// validation's interval) and scores each, against `retrained` too if given (a model trained
/// on the plant at the run's end); the runs are returned beside their scores.
///
/// # Errors
/// [`ScoringError`] if a setting is invalid or a model cannot run.
pub fn score_scenario(
    file: &ModelFile,
    configs: &[AdapterConfig],
    samples: &[Sample],
    validation: &ScenarioValidation,
    retrained: Option<&ModelFile>,
) -> Result<Vec<(ScenarioScore, AdaptationRun)>, ScoringError> {
    let [from, until] = validation.adapt_between_s;
    let runs = configs
        .iter()
        .map(|config| run_adaptation(file, config, samples, from, until))
        .collect::<Result<Vec<_>, _>>()?;
    let [before, after] = validation.errors(file)?;
    let retrained = validation.retrained(retrained)?;
    let followed: Vec<TrackedRun> =
        runs.iter().map(|run| TrackedRun { label: String::new(), updates: &run.updates }).collect();
    let tracking = track(
        file,
        &followed,
        &validation.plant,
        &validation.data,
        &validation.measure,
        validation.washout,
        [0.0, validation.duration_s, TRACKING_EVERY_S],
    )?;
    let mut scores = Vec::with_capacity(runs.len());
    for (run, errors) in runs.into_iter().zip(&tracking.runs) {
        let adapted = evaluate(&run.adapted, &validation.after, &validation.measure, validation.washout)?;
        let (harm_ratio, harm_at_s) = errors
            .iter()
            .zip(&tracking.unadapted)
            .zip(&tracking.times)
            .map(|((adapted, unadapted), &t)| (adapted / unadapted, t))
            .fold((f64::NEG_INFINITY, 0.0), |worst, here| if here.0 > worst.0 { here } else { worst });
        let times: Vec<f64> = run.updates.iter().map(|u| u.solve_ms).collect();
        let [solve_ms_median, solve_ms_p99] = percentiles(&times, [0.5, 0.99]);
        let at_drift_end = validation.at_drift_end(file, &run, &adapted)?;
        let ends =
            EndRatios::new(validation.drift_end_s, at_drift_end, &adapted, &before, retrained.as_ref());
        let score = ScenarioScore {
            reduction: 1.0 - adapted.avg / after.avg,
            ratio_to_before: adapted.avg / before.avg,
            unadapted_before: before.clone(),
            unadapted_after: after.clone(),
            adapted_after: adapted,
            solve_ms_median,
            solve_ms_p99,
            updates: run.updates.len(),
            accepted: run.updates.iter().filter(|u| u.accepted).count(),
            harm_ratio,
            harm_at_s,
            retrained_after: retrained.clone(),
            ends,
        };
        scores.push((score, run));
    }
    Ok(scores)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::scenario_samples;

    /// The shipped LSTM, its dataset's settings and the dataset.
    fn lstm_and_data() -> (ModelFile, DatasetConfig, crate::data::Dataset) {
        let file = ModelFile::from_json(include_str!("../../models/lstm.json")).unwrap();
        let config = DatasetConfig::paper(file.provenance.data_seed);
        let dataset = generate_dataset(&config);
        (file, config, dataset)
    }

    #[test]
    fn the_papers_validation_is_the_datasets_test_and_drift_splits() {
        let (_, config, dataset) = lstm_and_data();
        let (measure, washout) = (&dataset.manifest.normalisation, dataset.manifest.washout_samples);
        let validation = ScenarioValidation::new(&Scenario::paper(), &config, measure, washout);
        assert_eq!(validation.before, dataset.sequences[Split::Test as usize]);
        assert_eq!(validation.after, dataset.sequences[Split::Drift as usize]);
        assert_eq!(validation.adapt_between_s, [100.0, 200.0]);
    }

    #[test]
    fn a_run_without_updates_does_no_harm_and_one_with_updates_is_scored() {
        let (file, config, dataset) = lstm_and_data();
        let (measure, washout) = (&dataset.manifest.normalisation, dataset.manifest.washout_samples);
        let scenario = Scenario { duration_s: 130.0, ..Scenario::paper() };
        let validation = ScenarioValidation::new(&scenario, &config, measure, washout);
        let samples = scenario_samples(&scenario);
        // A window longer than the run: no update, so the adapted model is the unadapted one.
        let never = AdapterConfig { horizon: 5000, ..AdapterConfig::paper() };
        let scores =
            score_scenario(&file, &[never, AdapterConfig::paper()], &samples, &validation, None).unwrap();
        let (idle, _) = &scores[0];
        assert_eq!(idle.updates, 0);
        assert_eq!(idle.adapted_after, idle.unadapted_after);
        // The run ends before its drift does: both scores are the run's end's.
        assert_eq!(idle.ends.drift_end_s, 130.0);
        assert_eq!(scores[1].0.ends.adapted_at_drift_end, scores[1].0.adapted_after);
        assert!(idle.retrained_after.is_none() && idle.ends.ratio_to_retrained.is_none());
        assert_eq!((idle.harm_ratio, idle.reduction), (1.0, 0.0));
        let (paper, run) = &scores[1];
        assert_eq!(paper.updates, 30, "updates for t in [100, 130) s");
        assert_eq!(paper.updates, run.updates.len());
        assert!(paper.harm_ratio > 1.0, "the paper's first windows harm: {}", paper.harm_ratio);
        assert!(paper.harm_at_s >= 100.0);
        assert_eq!(paper.ratio_to_before, paper.adapted_after.avg / paper.unadapted_before.avg);
        assert!(paper.solve_ms_median > 0.0 && paper.solve_ms_p99 >= paper.solve_ms_median);
    }

    #[test]
    fn updates_after_the_drift_leave_its_end_scored_with_the_weights_in_force_then() {
        let (file, config, dataset) = lstm_and_data();
        let (measure, washout) = (&dataset.manifest.normalisation, dataset.manifest.washout_samples);
        let ramp = "duration_s = 130.0\nseed = 7\n[[drift]]\nparameter = \"kA\"\nshape = \"ramp\"\n\
                    t_start = 100.0\nt_end = 110.0\nto = 0.326\n";
        let scenario: Scenario = toml::from_str::<Scenario>(ramp).unwrap().validate().unwrap();
        assert_eq!((scenario.adaptation_interval(), scenario.drift_end()), ([100.0, 110.0], 110.0));
        let scenario = Scenario { adapt_between_s: Some([100.0, 130.0]), ..scenario };
        let validation = ScenarioValidation::new(&scenario, &config, measure, washout);
        let samples = scenario_samples(&scenario);
        // The unadapted model as its own retrained baseline: the ratio to it at the run's end
        // is what the reduction leaves.
        let scores =
            score_scenario(&file, &[AdapterConfig::paper()], &samples, &validation, Some(&file)).unwrap();
        let (score, run) = &scores[0];
        assert_eq!(score.retrained_after.as_ref(), Some(&score.unadapted_after));
        let share = score.adapted_after.avg / score.unadapted_after.avg;
        assert_eq!(score.ends.ratio_to_retrained, Some(share));
        // At 110 s the weights of the first ten windows are in force, not the last.
        let mut at_110 = file.clone();
        let theta = weights_in_force(&run.updates, 110.0, |k| validation.plant.sample_time(k)).unwrap();
        at_110.model.set_params(theta).unwrap();
        let expected = evaluate(&at_110, &validation.after, measure, washout).unwrap();
        assert_eq!(score.ends.adapted_at_drift_end, expected);
        assert_ne!(score.ends.adapted_at_drift_end, score.adapted_after);
        let before = score.unadapted_before.avg;
        assert_eq!(score.ends.ratio_to_before_at_drift_end, expected.avg / before);
        assert_eq!(
            score.ends.ratio_to_retrained_at_drift_end,
            Some(expected.avg / score.unadapted_after.avg)
        );
    }
}
