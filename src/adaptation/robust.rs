//! The window loss: the paper's squared residuals, or Huber's loss, which counts a residual
//! beyond a threshold linearly instead of quadratically.
//!
//! Why: on a plant that does not move at all, the squared loss alone degrades a correct model
//! (the LSTM's 0.20e-5 becomes 0.46e-5 after 100 s of adapting with μ = 30 and a readout μ_y
//! of 0.03). Most windows are explained to the model's own structural error, but one in a
//! hundred, around a transient the model was never right about, costs a hundred times the
//! median window; squared, its few large residuals drag every weight towards them, and the
//! model random-walks.
//! A drift, by contrast, shows as many moderate residuals of one sign, which Huber's loss still
//! follows. The threshold is relative, k times a running median of the residuals' size, so it
//! needs no units and follows the drift's own level.
//!
//! The loss enters the window problem as one weight per residual, w = min(1, c / |r|) with r
//! the residual at the prior weights: one iteratively-reweighted least-squares step, whose
//! gradient at the prior is that of Huber's loss. The solvers are unchanged.

use super::config::{invalid, SettingsError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How a window's residuals are counted.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WindowLoss {
    /// The paper's Σ ‖y − ŷ‖².
    #[default]
    Squared,
    /// Huber's loss with threshold c = k σ̂: each residual r (at the prior weights) weighted by
    /// min(1, c / |r|). σ̂ is the median |r| of each window, smoothed over windows.
    Huber {
        /// k, the threshold in units of the running residual scale, > 0.
        threshold: f64,
        /// Smoothing β of the residual scale per window, σ̂ ← β σ̂ + (1 − β) median |r|, in
        /// [0, 1); the first window sets it.
        #[serde(default = "default_smoothing")]
        smoothing: f64,
    },
}

fn default_smoothing() -> f64 {
    0.95
}

impl WindowLoss {
    /// Huber's loss with threshold k and the default smoothing.
    pub fn huber(threshold: f64) -> Self {
        Self::Huber { threshold, smoothing: default_smoothing() }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), SettingsError> {
        match *self {
            Self::Squared => Ok(()),
            Self::Huber { threshold, smoothing } => {
                if !(threshold.is_finite() && threshold > 0.0) {
                    return Err(invalid(
                        "loss.threshold",
                        format!("Huber threshold must be finite and > 0, got {threshold}"),
                    ));
                }
                if !(0.0..1.0).contains(&smoothing) {
                    return Err(invalid(
                        "loss.smoothing",
                        format!("Huber smoothing must be in [0, 1), got {smoothing}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// The weight of each residual in `residuals` (taken at the prior weights) and the updated
    /// residual scale; `None` for the squared loss, which weighs every residual 1. `scale` is
    /// the running σ̂, `None` before the first window.
    pub fn residual_weights(&self, residuals: &[f64], scale: Option<f64>) -> Option<(Vec<f64>, f64)> {
        let Self::Huber { threshold, smoothing } = *self else { return None };
        let median = median_abs(residuals)?;
        let scale = scale.map_or(median, |s| smoothing * s + (1.0 - smoothing) * median);
        let c = threshold * scale;
        let weights = residuals.iter().map(|r| huber_weight(*r, c)).collect();
        Some((weights, scale))
    }
}

/// min(1, c / |r|): 1 inside the threshold, falling as 1/|r| outside; 1 for a zero threshold
/// (a window without residuals to scale by).
fn huber_weight(r: f64, c: f64) -> f64 {
    if c > 0.0 && r.abs() > c {
        c / r.abs()
    } else {
        1.0
    }
}

/// The median of |v|, `None` for an empty or non-finite slice.
pub(super) fn median_abs(values: &[f64]) -> Option<f64> {
    let mut sizes: Vec<f64> = values.iter().map(|v| v.abs()).collect();
    if sizes.is_empty() || sizes.iter().any(|v| !v.is_finite()) {
        return None;
    }
    sizes.sort_by(f64::total_cmp);
    let mid = sizes.len() / 2;
    Some(if sizes.len() % 2 == 0 { 0.5 * (sizes[mid - 1] + sizes[mid]) } else { sizes[mid] })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_squared_loss_weighs_nothing() {
        assert_eq!(WindowLoss::Squared.residual_weights(&[1.0, -5.0], None), None);
    }

    #[test]
    fn residuals_beyond_the_threshold_count_linearly() {
        let loss = WindowLoss::Huber { threshold: 2.0, smoothing: 0.5 };
        // median |r| = 1, so c = 2: the residual of 8 gets weight c / |r| = 1/4.
        let (w, scale) = loss.residual_weights(&[1.0, -1.0, 8.0], None).unwrap();
        assert_eq!(scale, 1.0);
        assert_eq!(w, vec![1.0, 1.0, 0.25]);
        // The next window's median (3) is smoothed into the scale: σ̂ = 0.5 · 1 + 0.5 · 3 = 2.
        let (w, scale) = loss.residual_weights(&[3.0, 3.0, -12.0], Some(1.0)).unwrap();
        assert_eq!(scale, 2.0);
        assert_eq!(w, vec![1.0, 1.0, 4.0 / 12.0]);
    }

    #[test]
    fn the_weighted_gradient_at_the_prior_is_hubers() {
        // d/dr of Huber's ρ(r) = r² (|r| <= c), 2c|r| − c² (|r| > c) is 2 w r with w = min(1, c/|r|).
        let c = 0.7;
        for r in [-3.0, -0.7, -0.2, 0.0, 0.5, 2.5] {
            let rho = |r: f64| if r.abs() <= c { r * r } else { 2.0 * c * r.abs() - c * c };
            let h = 1e-6;
            let numeric = (rho(r + h) - rho(r - h)) / (2.0 * h);
            assert!((numeric - 2.0 * huber_weight(r, c) * r).abs() < 1e-6, "r = {r}");
        }
    }

    #[test]
    fn bad_settings_and_residuals_are_refused() {
        assert!(WindowLoss::huber(0.0).validate().is_err());
        assert!(WindowLoss::huber(f64::NAN).validate().is_err());
        assert!(WindowLoss::Huber { threshold: 1.0, smoothing: 1.0 }.validate().is_err());
        assert!(WindowLoss::huber(0.1).validate().is_ok());
        assert_eq!(WindowLoss::huber(1.0).residual_weights(&[], None), None);
        assert_eq!(WindowLoss::huber(1.0).residual_weights(&[f64::NAN], None), None);
        // All residuals zero: nothing to scale by, every weight 1.
        assert_eq!(WindowLoss::huber(1.0).residual_weights(&[0.0, 0.0], None), Some((vec![1.0, 1.0], 0.0)));
    }
}
