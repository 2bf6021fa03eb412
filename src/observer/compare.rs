//! Estimators against a plant whose state is known: the plant is a network itself.
//!
//! For each plant model, trial and mismatch level: the plant starts from a random state (the
//! state its own model reaches after a burn-in of random inputs from zero) and is driven by
//! piecewise-constant inputs, uniform in [-1, 1] and held for a random number of samples; its
//! outputs, plus Gaussian noise, are what the estimators see. Each estimator starts from the
//! zero state and runs on the *estimator model*: the plant's model itself (mismatch 0) or a copy
//! whose weights are perturbed by w_j (1 + m ξ_j), ξ_j ~ N(0, 1) (mismatch m, the realistic
//! case for adaptation; for an ESN both the reservoir and the readout).
//! At every sample k the estimate x̂_k (before y_k is seen, as a window start uses it) is
//! compared with the plant's x_k, and its output g(x̂_k) with the noise-free plant output.
//! Trials and mismatch levels share the input sequences, the initial states and the
//! perturbation directions, so the rows of a table differ only in what they name.
//!
//! What it shows for the shipped LSTM and GRU with the default settings: their open-loop state
//! forgets a wrong start within about 50 samples, so the observers matter in two places, the
//! first window after a reset (output error roughly halved) and, with a mismatched model, for
//! good (output error a third to a quarter of open loop's; the LSTM's state error about a
//! quarter lower, the GRU's only slightly). With an exact model and noisy outputs the observers
//! settle at a small noise-driven error where open loop has none. A stable ESN forgets its
//! start within a few samples and its error is the model's one-step error, which no estimator
//! removes.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{EstimatorConfig, KalmanConfig, LstmGainDesign, ObserverError, StateEstimator};
use crate::models::{AnyModel, Esn, Family, RecurrentModel, Reservoir};
use crate::rng::Rng;

/// Settings of [`compare_estimators`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ComparisonConfig {
    /// Samples per trial.
    pub samples: usize,
    /// Sample ranges `[start, end)` over which errors are reported.
    pub windows: Vec<[usize; 2]>,
    /// Independent trials (inputs, initial state, perturbation) per plant.
    pub trials: usize,
    /// Standard deviation of the output noise, normalised units.
    pub noise_std: f64,
    /// Relative weight perturbations m of the estimator model; 0 is the matched case.
    pub mismatch: Vec<f64>,
    /// Shortest hold of an input level, samples.
    pub hold_min: usize,
    /// Longest hold of an input level, samples.
    pub hold_max: usize,
    /// Samples of random input that produce the plant's initial state.
    pub burn_in: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// The estimators; those that do not apply to a family are skipped for it.
    pub estimators: Vec<EstimatorConfig>,
}

impl Default for ComparisonConfig {
    fn default() -> Self {
        Self {
            samples: 1000,
            windows: vec![[0, 50], [50, 200], [200, 1000]],
            trials: 4,
            noise_std: 0.01,
            mismatch: vec![0.0, 0.05],
            hold_min: 5,
            hold_max: 30,
            burn_in: 300,
            seed: 7,
            estimators: vec![
                EstimatorConfig::OpenLoop,
                EstimatorConfig::LstmGates(LstmGainDesign::default()),
                EstimatorConfig::LstmGates(LstmGainDesign::match_kalman()),
                EstimatorConfig::Kalman(KalmanConfig::default()),
                EstimatorConfig::Kalman(KalmanConfig {
                    mode: super::KalmanMode::SteadyState,
                    ..KalmanConfig::default()
                }),
            ],
        }
    }
}

impl ComparisonConfig {
    fn validate(&self) -> Result<(), ObserverError> {
        let bad = |m: String| Err(ObserverError::InvalidSettings(m));
        if self.samples == 0 || self.trials == 0 {
            return bad("samples and trials must be at least 1".into());
        }
        if let Some(w) = self.windows.iter().find(|w| w[0] >= w[1] || w[1] > self.samples) {
            return bad(format!("window {w:?} is empty or beyond {} samples", self.samples));
        }
        if self.hold_min == 0 || self.hold_min > self.hold_max {
            return bad("need 1 <= hold_min <= hold_max".into());
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return bad("noise_std must be finite and >= 0".into());
        }
        if self.mismatch.iter().any(|m| !(m.is_finite() && *m >= 0.0)) {
            return bad("mismatch levels must be finite and >= 0".into());
        }
        Ok(())
    }
}

/// Errors of one estimator over one sample range, pooled over trials.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WindowErrors {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// RMS of x̂_k − x_k over samples, states and trials.
    pub state_rms: f64,
    /// RMS of g(x̂_k) − y_k (noise-free) over samples, outputs and trials.
    pub output_rms: f64,
}

/// One row of the comparison: a plant, a mismatch level and an estimator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ComparisonCase {
    /// Index of the plant in the list given.
    pub plant: usize,
    /// The plant's family.
    #[schemars(with = "String")]
    pub family: Family,
    /// Its number of states.
    pub n_states: usize,
    /// Relative weight perturbation of the estimator model.
    pub mismatch: f64,
    /// Estimator name ([`StateEstimator::name`]).
    pub estimator: String,
    /// For the gate observer, the mean over trials of its convergence bound ρ(A_o) on the
    /// estimator model (< 1 certifies convergence) and of the model's own ρ(A_δ).
    pub observer_rho: Option<[f64; 2]>,
    /// Errors per sample range, in the order of [`ComparisonConfig::windows`].
    pub windows: Vec<WindowErrors>,
}

/// What [`compare_estimators`] measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ComparisonReport {
    /// The settings used.
    pub config: ComparisonConfig,
    /// One row per plant, mismatch level and applicable estimator.
    pub cases: Vec<ComparisonCase>,
}

impl ComparisonReport {
    /// The rows of `family` at `mismatch` for `estimator`, if measured.
    pub fn find(&self, family: Family, mismatch: f64, estimator: &str) -> Option<&ComparisonCase> {
        self.cases.iter().find(|c| c.family == family && c.mismatch == mismatch && c.estimator == estimator)
    }

    /// A plain-text table: one line per case, state and output RMS per window.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ =
            write!(out, "{:<6} {:>8} {:<14} {:>17}", "family", "mismatch", "estimator", "rho_obs/rho_model");
        for w in &self.config.windows {
            let _ = write!(out, " {:>17}", format!("x/y {}-{}", w[0], w[1]));
        }
        out.push('\n');
        for c in &self.cases {
            let rho = c.observer_rho.map_or_else(|| "-".to_string(), |r| format!("{:.2}/{:.2}", r[0], r[1]));
            let _ = write!(out, "{:<6} {:>8} {:<14} {:>17}", c.family.name(), c.mismatch, c.estimator, rho);
            for w in &c.windows {
                let _ = write!(out, " {:>8.4} {:>8.4}", w.state_rms, w.output_rms);
            }
            out.push('\n');
        }
        out
    }
}

/// Piecewise-constant inputs uniform in [-1, 1], each level held for `hold_min..=hold_max`
/// samples.
fn random_inputs(rng: &mut Rng, samples: usize, nu: usize, hold_min: usize, hold_max: usize) -> Vec<f64> {
    let mut inputs = Vec::with_capacity(samples * nu);
    while inputs.len() < samples * nu {
        let level: Vec<f64> = (0..nu).map(|_| rng.uniform_in(-1.0, 1.0)).collect();
        let hold = rng.integer_in(hold_min as u64, hold_max as u64) as usize;
        for _ in 0..hold {
            inputs.extend_from_slice(&level);
        }
    }
    inputs.truncate(samples * nu);
    inputs
}

/// One trial's plant data.
struct Trial {
    inputs: Vec<f64>,
    /// True states x_0 … x_{T-1}, row-major.
    states: Vec<f64>,
    /// Noise-free outputs.
    outputs: Vec<f64>,
    /// Outputs with noise, what the estimators see.
    measured: Vec<f64>,
    /// The generator of ξ, cloned for each mismatch level so that all levels share ξ.
    direction: Rng,
}

fn plant_trial(plant: &AnyModel, config: &ComparisonConfig, plant_index: usize, trial: usize) -> Trial {
    let (nu, ny, nx) = (plant.n_inputs(), plant.n_outputs(), plant.n_states());
    let stream = |purpose: u64| Rng::for_stream(config.seed, &[plant_index as u64, trial as u64, purpose]);
    let (hold_min, hold_max) = (config.hold_min, config.hold_max);
    let burn_in = random_inputs(&mut stream(0), config.burn_in, nu, hold_min, hold_max);
    let inputs = random_inputs(&mut stream(1), config.samples, nu, hold_min, hold_max);
    let mut noise = stream(2);
    let direction = stream(3);

    let mut x = plant.initial_state();
    let mut next = vec![0.0; nx];
    for u in burn_in.chunks_exact(nu) {
        plant.step(&x, u, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    let mut states = Vec::with_capacity(config.samples * nx);
    let mut outputs = vec![0.0; config.samples * ny];
    for (u, y) in inputs.chunks_exact(nu).zip(outputs.chunks_exact_mut(ny)) {
        states.extend_from_slice(&x);
        plant.output(&x, u, y);
        plant.step(&x, u, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    let measured = outputs.iter().map(|y| y + config.noise_std * noise.normal()).collect();
    Trial { inputs, states, outputs, measured, direction }
}

/// The estimator model: every weight perturbed by w_j (1 + m ξ_j), for an ESN the fixed
/// reservoir as well as the readout (a readout-only error would leave the state exact).
fn perturbed(plant: &AnyModel, direction: &Rng, mismatch: f64) -> Result<AnyModel, ObserverError> {
    if mismatch == 0.0 {
        return Ok(plant.clone());
    }
    let mut xi = direction.clone();
    let mut perturb =
        |values: &[f64]| -> Vec<f64> { values.iter().map(|w| w * (1.0 + mismatch * xi.normal())).collect() };
    let theta = perturb(plant.params());
    Ok(match plant {
        AnyModel::Esn(esn) => {
            let r = esn.reservoir();
            let reservoir = Reservoir { w_x: perturb(&r.w_x), w_u: perturb(&r.w_u), bias: perturb(&r.bias) };
            AnyModel::Esn(Esn::from_parts(*esn.config(), esn.n_inputs(), esn.n_outputs(), reservoir, &theta)?)
        }
        _ => {
            let mut model = plant.clone();
            model.set_params(&theta)?;
            model
        }
    })
}

/// Squared-error sums per window.
#[derive(Clone, Copy, Default)]
struct Sums {
    state: f64,
    output: f64,
    state_count: usize,
    output_count: usize,
}

/// Runs every applicable estimator on every plant (LSTM, GRU, ESN, …) at every mismatch level;
/// see the module documentation for the set-up.
///
/// # Errors
/// [`ObserverError`] for invalid settings, or an estimator that could not be built (a failed
/// gain design).
pub fn compare_estimators(
    plants: &[AnyModel],
    config: &ComparisonConfig,
) -> Result<ComparisonReport, ObserverError> {
    config.validate()?;
    let mut cases = Vec::new();
    for (p, plant) in plants.iter().enumerate() {
        let (nu, ny, nx) = (plant.n_inputs(), plant.n_outputs(), plant.n_states());
        let trials: Vec<Trial> = (0..config.trials).map(|t| plant_trial(plant, config, p, t)).collect();
        for &mismatch in &config.mismatch {
            let models = trials
                .iter()
                .map(|t| perturbed(plant, &t.direction, mismatch))
                .collect::<Result<Vec<_>, _>>()?;
            let first_case = cases.len();
            for estimator_config in config.estimators.iter().filter(|e| e.applies_to(plant.family())) {
                // Two settings can give the same estimator for this plant (the automatic Kalman
                // choice is the steady-state gain for a large reservoir): measure it once.
                let name = estimator_config.build(&models[0])?.name();
                if cases[first_case..].iter().any(|c: &ComparisonCase| c.estimator == name) {
                    continue;
                }
                let mut sums = vec![Sums::default(); config.windows.len()];
                let mut rho = [0.0; 2];
                let mut y_hat = vec![0.0; ny];
                for (trial, model) in trials.iter().zip(&models) {
                    let mut estimator = estimator_config.build(model)?;
                    if let super::AnyEstimator::LstmGates(o) = &estimator {
                        rho[0] += o.bound().rho / config.trials as f64;
                        rho[1] += o.bound().model_rho / config.trials as f64;
                    }
                    for k in 0..config.samples {
                        let x_true = &trial.states[k * nx..(k + 1) * nx];
                        let u = &trial.inputs[k * nu..(k + 1) * nu];
                        let y_true = &trial.outputs[k * ny..(k + 1) * ny];
                        model.output(estimator.state(), u, &mut y_hat);
                        let dx: f64 =
                            estimator.state().iter().zip(x_true).map(|(a, b)| (a - b).powi(2)).sum();
                        let dy: f64 = y_hat.iter().zip(y_true).map(|(a, b)| (a - b).powi(2)).sum();
                        for (s, w) in sums.iter_mut().zip(&config.windows) {
                            if (w[0]..w[1]).contains(&k) {
                                s.state += dx;
                                s.output += dy;
                                s.state_count += nx;
                                s.output_count += ny;
                            }
                        }
                        estimator.update(model, u, &trial.measured[k * ny..(k + 1) * ny]);
                    }
                }
                let windows = sums
                    .iter()
                    .zip(&config.windows)
                    .map(|(s, w)| WindowErrors {
                        start: w[0],
                        end: w[1],
                        state_rms: (s.state / s.state_count as f64).sqrt(),
                        output_rms: (s.output / s.output_count as f64).sqrt(),
                    })
                    .collect();
                cases.push(ComparisonCase {
                    plant: p,
                    family: plant.family(),
                    n_states: nx,
                    mismatch,
                    estimator: name.to_string(),
                    observer_rho: matches!(estimator_config, EstimatorConfig::LstmGates(_)).then_some(rho),
                    windows,
                });
            }
        }
    }
    Ok(ComparisonReport { config: config.clone(), cases })
}
