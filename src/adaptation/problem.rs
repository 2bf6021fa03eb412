//! One moving-horizon window problem (eq. 2 of the paper):
//!
//! ```text
//! Θ*_k = argmin_Θ  Σ_{i=0..N} ‖y_{k-i} − ŷ_{k-i}(Θ)‖² + Σ_j w_j (Θ_j − Θ̄_j)²
//! ```
//!
//! where ŷ is the model simulated from the state estimate x̂_{k-N} with the window's inputs, and
//! Θ̄ = Θ*_{k-N} is the prior. The paper's prior weight is a scalar, w_j = μ; a curvature-weighted
//! prior gives each weight its own w_j. A robust loss (see `robust`) weighs each residual too:
//! Σ_i v_i r_i², all v_i = 1 in the paper's problem.

use crate::models::{ModelError, RecurrentModel, WindowJacobian, Workspace};

/// The data and weighting of one window, in the model's normalised units.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WindowProblem {
    /// State estimate at the window's first sample, x̂_{k-N}.
    pub initial_state: Vec<f64>,
    /// u_{k-N} … u_k, flat (N + 1 samples).
    pub inputs: Vec<f64>,
    /// y_{k-N} … y_k, flat (N + 1 samples).
    pub outputs: Vec<f64>,
    /// The prior Θ̄ = Θ*_{k-N}.
    pub prior: Vec<f64>,
    /// Prior weight of each parameter (all μ for the paper's problem).
    pub prior_weights: Vec<f64>,
    /// Weight of each squared residual, one per output value (flat like `outputs`); empty for
    /// the paper's problem, where every weight is 1.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub residual_weights: Vec<f64>,
}

/// Why a problem cannot be solved as given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ProblemError {
    /// A vector has the wrong length for the model.
    #[error("{what}: expected {expected} values, got {found}")]
    Dimension {
        /// Which vector.
        what: &'static str,
        /// Length the model needs.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// A value is NaN or infinite, or a prior weight is negative.
    #[error("{0} must be finite (and prior weights >= 0)")]
    NotFinite(&'static str),
    /// The model refused the data.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl WindowProblem {
    /// Checks every length and value against `model`.
    pub fn validate(&self, model: &dyn RecurrentModel) -> Result<(), ProblemError> {
        let samples = self.outputs.len() / model.n_outputs().max(1);
        let checks: [(&'static str, &[f64], usize); 5] = [
            ("initial_state", &self.initial_state, model.n_states()),
            ("inputs", &self.inputs, samples * model.n_inputs()),
            ("outputs", &self.outputs, samples * model.n_outputs()),
            ("prior", &self.prior, model.n_params()),
            ("prior_weights", &self.prior_weights, model.n_params()),
        ];
        for (what, values, expected) in checks {
            if values.len() != expected || (what == "outputs" && samples == 0) {
                return Err(ProblemError::Dimension { what, expected, found: values.len() });
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(ProblemError::NotFinite(what));
            }
        }
        if self.prior_weights.iter().any(|&w| w < 0.0) {
            return Err(ProblemError::NotFinite("prior_weights"));
        }
        let weights = &self.residual_weights;
        if !weights.is_empty() && weights.len() != self.outputs.len() {
            return Err(ProblemError::Dimension {
                what: "residual_weights",
                expected: self.outputs.len(),
                found: weights.len(),
            });
        }
        if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(ProblemError::NotFinite("residual_weights"));
        }
        Ok(())
    }

    /// Number of samples in the window (N + 1).
    pub fn samples(&self, model: &dyn RecurrentModel) -> usize {
        self.outputs.len() / model.n_outputs()
    }

    /// The prior term Σ w_j (Θ_j − Θ̄_j)².
    pub fn prior_cost(&self, theta: &[f64]) -> f64 {
        theta.iter().zip(&self.prior).zip(&self.prior_weights).map(|((t, p), w)| w * (t - p) * (t - p)).sum()
    }

    /// Output residuals ŷ − y of the model's current weights, each scaled by the square root of
    /// its weight, written into `residuals`.
    pub fn residuals(
        &self,
        model: &dyn RecurrentModel,
        residuals: &mut Vec<f64>,
    ) -> Result<(), ProblemError> {
        let sim = model.simulate(&self.initial_state, &self.inputs)?;
        residuals.clear();
        residuals.extend(sim.outputs.iter().zip(&self.outputs).map(|(p, m)| p - m));
        self.weigh(residuals, None);
        Ok(())
    }

    /// The whole cost J(Θ) of the model's current weights.
    pub fn cost(&self, model: &dyn RecurrentModel) -> Result<f64, ProblemError> {
        let mut r = Vec::new();
        self.residuals(model, &mut r)?;
        Ok(r.iter().map(|v| v * v).sum::<f64>() + self.prior_cost(model.params()))
    }

    /// Residuals and their Jacobian with respect to Θ at the model's current weights, both
    /// weighted as in [`residuals`](Self::residuals).
    pub fn linearise(
        &self,
        model: &dyn RecurrentModel,
        workspace: &mut Workspace,
        jacobian: &mut WindowJacobian,
        residuals: &mut Vec<f64>,
    ) -> Result<(), ProblemError> {
        model.window_jacobian_in(workspace, &self.initial_state, &self.inputs, jacobian)?;
        residuals.clear();
        residuals.extend(jacobian.outputs.iter().zip(&self.outputs).map(|(p, m)| p - m));
        self.weigh(residuals, Some(&mut jacobian.d_theta));
        Ok(())
    }

    /// Scales each residual, and its row of the Jacobian, by the square root of its weight, so
    /// that the plain sum of squares is the weighted cost.
    fn weigh(&self, residuals: &mut [f64], jacobian: Option<&mut nalgebra::DMatrix<f64>>) {
        if self.residual_weights.is_empty() {
            return;
        }
        let roots: Vec<f64> = self.residual_weights.iter().map(|w| w.sqrt()).collect();
        residuals.iter_mut().zip(&roots).for_each(|(r, s)| *r *= s);
        if let Some(j) = jacobian {
            // Column by column: the matrix is stored by columns, and a column holds every
            // residual's derivative by one weight.
            let rows = j.nrows().max(1);
            for column in j.as_mut_slice().chunks_exact_mut(rows) {
                column.iter_mut().zip(&roots).for_each(|(d, s)| *d *= s);
            }
        }
    }
}
