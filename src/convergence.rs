//! Proposition 1 of the paper, measured: a plant that is itself the network with weights Θ°,
//! an adapter started from perturbed weights, and the error ε_k = ‖Θ° − Θ*_k‖² over windows.
//!
//! The proposition bounds the contraction per window by 2μ / (μ/2 + δ), δ the constant of
//! Assumption 1: ‖Γ_k(Θ°, Θ)‖² ≥ δ ‖Θ° − Θ‖², Γ_k the window's output reconstruction error.
//! Here δ is estimated along the run as the ratio ‖Γ_k(Θ°, Θ*_k)‖² / ε_k at each solution (an
//! "effective" δ: in the worst direction it is zero whenever a window has fewer residuals than
//! the network has weights, as a 44-residual window of a 724-weight LSTM does).

use crate::adaptation::{Adapter, AdapterConfig, Sample, SettingsError};
use crate::data::{Excitation, Normalisation};
use crate::models::{AnyModel, ModelError, RecurrentModel};
use crate::rng::Rng;
use serde::Serialize;

/// Why the experiment could not be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConvergenceError {
    /// The adapter refused its settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The network refused the excitation or the perturbed weights.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// One window of the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConvergencePoint {
    /// Window number, from 1.
    pub window: u64,
    /// ε_k = ‖Θ° − Θ*_k‖².
    pub epsilon: f64,
    /// ‖Γ_k(Θ°, Θ*_k)‖²: the window's output error at the solution.
    pub reconstruction: f64,
}

/// The run and its summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergenceReport {
    /// μ.
    pub mu: f64,
    /// N.
    pub horizon: usize,
    /// ε before the first window.
    pub epsilon_0: f64,
    /// Every window.
    pub points: Vec<ConvergencePoint>,
    /// Median over windows of ε_k / ε_{k−N}.
    pub measured_contraction: f64,
    /// Median over windows of ‖Γ_k‖² / ε_k.
    pub effective_delta: f64,
    /// 2μ / (μ/2 + δ) with the effective δ; below 1 is Proposition 1's condition.
    pub bound: f64,
}

/// Runs the experiment: `plant` is the network with Θ°; the adapter starts from Θ° plus a
/// uniform perturbation of relative size `perturbation`, and sees `samples` samples of the
/// excitation protocol (in the model's normalised units, noise-free).
///
/// # Errors
/// [`ConvergenceError`] if the settings are invalid or the network cannot run.
pub fn convergence_run(
    plant: &AnyModel,
    config: &AdapterConfig,
    perturbation: f64,
    samples: usize,
    seed: u64,
) -> Result<ConvergenceReport, ConvergenceError> {
    let identity = Normalisation {
        input_min: vec![-1.0; plant.n_inputs()],
        input_max: vec![1.0; plant.n_inputs()],
        output_min: vec![-1.0; plant.n_outputs()],
        output_max: vec![1.0; plant.n_outputs()],
    };
    let excitation = Excitation {
        input_min: vec![-1.0; plant.n_inputs()],
        input_max: vec![1.0; plant.n_inputs()],
        ..Excitation::paper()
    };
    let mut rng = Rng::for_stream(seed, &[7]);
    let inputs = excitation.generate(&mut rng, samples);
    let flat: Vec<f64> = inputs.iter().flatten().copied().collect();
    let outputs = plant.simulate(&plant.initial_state(), &flat)?.outputs;
    let truth = plant.params().to_vec();
    let mut student = plant.clone();
    let start: Vec<f64> =
        truth.iter().map(|t| t + perturbation * t.abs().max(0.1) * rng.uniform_in(-1.0, 1.0)).collect();
    student.set_params(&start)?;
    let error = |theta: &[f64]| theta.iter().zip(&truth).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    let epsilon_0 = error(&start);
    let mut adapter = Adapter::new(student, identity, config.clone())?;
    let mut points = Vec::new();
    for (k, u) in inputs.iter().enumerate() {
        let n_y = plant.n_outputs();
        let y = outputs[n_y * k..n_y * (k + 1)].to_vec();
        // The network is its own plant, with no clock of its own: one unit of time per sample.
        let sample = Sample { seq: k as u64, t: k as f64, u: u.clone(), y };
        if let Ok(Some(update)) = adapter.push(&sample) {
            let reconstruction = adapter
                .last_problem()
                .and_then(|p| {
                    p.cost(adapter.model()).ok().map(|c| c - p.prior_cost(adapter.model().params()))
                })
                .unwrap_or(f64::NAN);
            points.push(ConvergencePoint {
                window: update.version,
                epsilon: error(&update.theta),
                reconstruction,
            });
        }
    }
    let ratios: Vec<f64> = std::iter::once(epsilon_0)
        .chain(points.iter().map(|p| p.epsilon))
        .collect::<Vec<_>>()
        .windows(2)
        .filter(|w| w[0] > 0.0)
        .map(|w| w[1] / w[0])
        .collect();
    let deltas: Vec<f64> =
        points.iter().filter(|p| p.epsilon > 0.0).map(|p| p.reconstruction / p.epsilon).collect();
    let measured_contraction = crate::stats::median(&ratios);
    let effective_delta = crate::stats::median(&deltas);
    let mu = config.mu;
    Ok(ConvergenceReport {
        mu,
        horizon: config.horizon,
        epsilon_0,
        points,
        measured_contraction,
        effective_delta,
        bound: 2.0 * mu / (0.5 * mu + effective_delta),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{LstmConfig, ModelConfig};

    #[test]
    fn epsilon_decreases_for_a_small_mu() {
        let plant = AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden: 4 }), 6, 4, 21).unwrap();
        let config = AdapterConfig { mu: 1e-3, horizon: 10, warmup: 50, ..AdapterConfig::paper() };
        let report = convergence_run(&plant, &config, 0.05, 3000, 3).unwrap();
        let last = report.points.last().unwrap().epsilon;
        assert!(last < 0.7 * report.epsilon_0, "ε {:.3e} -> {last:.3e}", report.epsilon_0);
        assert!(report.measured_contraction < 1.0);
    }
}
