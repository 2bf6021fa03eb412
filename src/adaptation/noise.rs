//! A prior that follows the measurement noise.
//!
//! In the maximum a posteriori reading of eq. (2), the window cost is
//! Σ ‖r‖² / σ² + ‖Θ − Θ*‖² / σ_Θ²: μ is the ratio of the measurement variance σ² to the
//! variance σ_Θ² by which the weights may move per window. A μ tuned on noise-free data is
//! then far too small for a noisy plant: the window's noise is fitted as if it were the plant
//! (the paper's setting takes a right LSTM to 145 times its error in 300 s of a plant whose
//! outputs carry 0.1 % noise, the scenario suite's `reactor2-09-still-noise-0.1`). Here σ² = σ₀² + σ̂², where σ₀ is the level the settings were
//! tuned at (the model's own error on a noise-free plant) and σ̂ a running estimate of the
//! white noise on the outputs, and every prior weight is multiplied by σ² / σ₀².
//!
//! σ̂ must not see the drift, which the adapter is there to follow, so it is read from the
//! residuals' second differences in time: r_{k+1} − 2 r_k + r_{k−1} of white noise has
//! variance 6 σ², while the model's error and the drift's are smooth at τ = 0.1 s and nearly
//! vanish in it. The median absolute second difference (divided by 0.6745 √6) ignores the
//! few samples where an input step puts a kink in the outputs.

use super::config::{invalid, SettingsError};
use super::robust::median_abs;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Settings of the noise-following prior.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NoiseFollowing {
    /// σ₀, the noise level (normalised output units) at which the prior weights are as set;
    /// the weights grow by 1 + σ̂² / σ₀². > 0.
    pub reference: f64,
    /// Smoothing β of the running variance per window, σ̂² ← β σ̂² + (1 − β) estimate, in
    /// [0, 1); the first window sets it.
    #[serde(default = "default_smoothing")]
    pub smoothing: f64,
}

fn default_smoothing() -> f64 {
    0.95
}

/// The consistency constant of the median absolute deviation for a Gaussian, times √6, the
/// standard deviation of a second difference of unit white noise.
const SECOND_DIFFERENCE_MAD: f64 = 0.674_489_750_196_081_7 * 2.449_489_742_783_178;

impl NoiseFollowing {
    /// With reference level σ₀ and the default smoothing.
    pub fn with_reference(reference: f64) -> Self {
        Self { reference, smoothing: default_smoothing() }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.reference.is_finite() && self.reference > 0.0) {
            return Err(invalid(
                "noise_following.reference",
                format!("noise reference must be finite and > 0, got {}", self.reference),
            ));
        }
        if !(0.0..1.0).contains(&self.smoothing) {
            return Err(invalid(
                "noise_following.smoothing",
                format!("noise smoothing must be in [0, 1), got {}", self.smoothing),
            ));
        }
        Ok(())
    }

    /// The running variance after a window whose residuals (flat, `n_outputs` per sample) are
    /// `residuals`, from `variance` before it (`None` before the first window); `variance`
    /// unchanged when the window is too short to tell.
    pub fn next_variance(&self, residuals: &[f64], n_outputs: usize, variance: Option<f64>) -> Option<f64> {
        let Some(estimate) = white_noise_variance(residuals, n_outputs) else { return variance };
        Some(variance.map_or(estimate, |v| self.smoothing * v + (1.0 - self.smoothing) * estimate))
    }

    /// The factor on every prior weight at running variance `variance`.
    pub fn factor(&self, variance: Option<f64>) -> f64 {
        1.0 + variance.unwrap_or(0.0) / (self.reference * self.reference)
    }
}

/// The variance of white noise on the outputs, from the median absolute second difference in
/// time of each output's residuals, pooled over outputs; `None` for fewer than three samples or
/// a non-finite residual.
pub fn white_noise_variance(residuals: &[f64], n_outputs: usize) -> Option<f64> {
    if n_outputs == 0 || residuals.iter().any(|r| !r.is_finite()) {
        return None;
    }
    let samples = residuals.len() / n_outputs;
    if samples < 3 {
        return None;
    }
    let at = |k: usize, i: usize| residuals[k * n_outputs + i];
    let second_differences: Vec<f64> = (1..samples - 1)
        .flat_map(|k| (0..n_outputs).map(move |i| (k, i)))
        .map(|(k, i)| at(k + 1, i) - 2.0 * at(k, i) + at(k - 1, i))
        .collect();
    let median = median_abs(&second_differences)?;
    Some((median / SECOND_DIFFERENCE_MAD).powi(2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn white_noise_is_measured_and_a_smooth_error_is_not() {
        let mut rng = Rng::new(3);
        let (samples, outputs, sigma) = (2000, 4, 0.01);
        // A smooth error (a slow sine, as a drift's) plus white noise of σ = 0.01.
        let smooth = |k: usize, i: usize| 0.5 * (k as f64 * 0.01 + i as f64).sin();
        let noisy: Vec<f64> =
            (0..samples * outputs).map(|j| smooth(j / outputs, j % outputs) + sigma * rng.normal()).collect();
        let estimate = white_noise_variance(&noisy, outputs).unwrap();
        assert!((estimate.sqrt() / sigma - 1.0).abs() < 0.05, "σ̂ = {}", estimate.sqrt());
        let clean: Vec<f64> = (0..samples * outputs).map(|j| smooth(j / outputs, j % outputs)).collect();
        assert!(white_noise_variance(&clean, outputs).unwrap().sqrt() < 1e-2 * sigma);
        assert_eq!(white_noise_variance(&noisy[..8], outputs), None);
        assert_eq!(white_noise_variance(&[f64::NAN; 12], outputs), None);
    }

    #[test]
    fn the_prior_grows_with_the_running_variance() {
        let follow = NoiseFollowing { reference: 0.1, smoothing: 0.5 };
        assert_eq!(follow.factor(None), 1.0);
        // σ̂ = σ₀: the measurement variance doubles, and so does every prior weight.
        assert!((follow.factor(Some(0.01)) - 2.0).abs() < 1e-12);
        let flat = [0.0; 12];
        assert_eq!(follow.next_variance(&flat, 4, None), Some(0.0));
        assert_eq!(follow.next_variance(&flat, 4, Some(0.02)), Some(0.01));
        assert_eq!(follow.next_variance(&flat[..4], 4, Some(0.02)), Some(0.02));
        assert!(NoiseFollowing::with_reference(0.0).validate().is_err());
        assert!(NoiseFollowing { reference: 1.0, smoothing: 1.0 }.validate().is_err());
    }
}
