//! The paper's drift experiment (Section III-D) and any other scenario's: a plant run excited
//! by the data protocol while its parameters drift, the adapter updating during the drift; the
//! plant samples it is fed, and how the adapted model is scored.
//!
//! # Layout
//! * `tracking`: [`track`], the error of the weights in force at each time against the plant
//!   as it is then.
//! * `scoring`: [`ScenarioValidation`] and [`score_scenario`], a scenario's before / after
//!   errors, its reduction and its harm ratio.

mod scoring;
mod tracking;

pub use scoring::{score_scenario, ScenarioScore, ScenarioValidation, ScoringError, TRACKING_EVERY_S};
pub use tracking::{track, weights_in_force, TrackedRun, Tracking};

use crate::adaptation::{Adapter, AdapterConfig, Sample, Update, WindowProblemFile, PROBLEM_FORMAT_VERSION};
use crate::data::add_measurement_noise;
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;

use crate::rng::Rng;
use crate::scenario::Scenario;

/// The samples of a scenario's run, as its simulator publishes them: excitation drawn from its
/// seed (stream 0), outputs of its plant plus its measurement noise (stream 1).
pub fn scenario_samples(scenario: &Scenario) -> Vec<Sample> {
    let mut rng = Rng::for_stream(scenario.seed, &[0]);
    let inputs = scenario.excitation().generate(&mut rng, scenario.samples());
    let plant = scenario.plant();
    let mut outputs = plant.simulate(&scenario.initial_state(), &inputs);
    if !scenario.is_noise_free() {
        add_measurement_noise(
            &mut outputs,
            &scenario.noise_sigma(),
            &mut Rng::for_stream(scenario.seed, &[1]),
        );
    }
    inputs
        .into_iter()
        .zip(outputs)
        .enumerate()
        .map(|(k, (u, y))| Sample { seq: k as u64, t: plant.sample_time(k), u, y })
        .collect()
}

/// What one adaptation run produced.
#[derive(Debug, Clone)]
pub struct AdaptationRun {
    /// Every update, in order.
    pub updates: Vec<Update>,
    /// The model file with the final weights.
    pub adapted: ModelFile,
}

/// Feeds `samples` to an adapter started from `file`'s model, with updates enabled for samples
/// whose time is in `[t_start, t_end)` (the config's `adapt_between_s` is replaced).
///
/// # Errors
/// A message if the adapter settings are invalid.
pub fn run_adaptation(
    file: &ModelFile,
    config: &AdapterConfig,
    samples: &[Sample],
    t_start: f64,
    t_end: f64,
) -> Result<AdaptationRun, String> {
    let config = AdapterConfig { adapt_between_s: Some([t_start, t_end]), ..config.clone() };
    let mut adapter = Adapter::for_model_file(file, config).map_err(|e| e.to_string())?;
    let mut updates = Vec::new();
    for sample in samples {
        if let Ok(Some(update)) = adapter.push(sample) {
            updates.push(update);
        }
    }
    let mut adapted = file.clone();
    adapted.model = adapter.model().clone();
    Ok(AdaptationRun { updates, adapted })
}

/// The window problem that the adapter solves at the first window ending at or after `t_at`
/// (updates running from `t_start`), with the model at its prior weights.
///
/// # Errors
/// A message if the settings are invalid or no window ends by the last sample.
pub fn export_window(
    file: &ModelFile,
    config: &AdapterConfig,
    samples: &[Sample],
    t_start: f64,
    t_at: f64,
) -> Result<WindowProblemFile, String> {
    let mut adapter = Adapter::for_model_file(file, config.clone()).map_err(|e| e.to_string())?;
    for sample in samples {
        let t = sample.t;
        adapter.set_updating(t >= t_start);
        if let Ok(Some(update)) = adapter.push(sample) {
            if t >= t_at {
                let problem = adapter.last_problem().cloned().ok_or("no window problem kept")?;
                let mut model = file.clone();
                model.model.set_params(&problem.prior).map_err(|e| e.to_string())?;
                return Ok(WindowProblemFile {
                    format_version: PROBLEM_FORMAT_VERSION,
                    model,
                    horizon: config.horizon,
                    mu: config.mu,
                    seq_end: update.seq_end,
                    problem,
                });
            }
        }
    }
    Err(format!("no window ends at or after t = {t_at} s"))
}
