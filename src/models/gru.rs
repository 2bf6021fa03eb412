//! GRU with a linear readout, in the form of Bonassi, Farina, Scattolini 2021.
//!
//! `x⁺ = z∘x + (1 − z)∘tanh(W_r u + U_r (f∘x) + b_r)`,
//! `z = σ(W_z u + U_z x + b_z)`, `f = σ(W_f u + U_f x + b_f)`, `y = U_y x + b_y`.
//! This is the variant whose δISS condition is known in closed form (the
//! reset gate multiplies the state before `U_r`), which is why it is used
//! here instead of the cuDNN/PyTorch GRU.
//!
//! # Parameter layout
//! For each gate in the order `z, f, r`: `W` (`hidden x n_inputs`,
//! row-major), `U` (`hidden x hidden`, row-major), `b` (`hidden`); then `U_y`
//! (`n_outputs x hidden`, row-major) and `b_y` (`n_outputs`).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::base::ModelBase;
use super::equations::Equations;
use super::gated::{draw_gated_weights, gated_param_count, GatedConfig, GatedLayout, GatedShape};
use super::linalg::{dot, inf_norm, sigmoid, tanh, to_matrix};
use super::traits::{Family, StateJacobians};
use super::ModelError;

/// Size of a GRU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GruConfig {
    /// Number of units.
    pub hidden: usize,
}

impl GatedConfig for GruConfig {
    const SHAPE: GatedShape = GatedShape { family: Family::Gru, gates: 3, states_per_unit: 1 };
    fn hidden(&self) -> usize {
        self.hidden
    }
}

impl Default for GruConfig {
    fn default() -> Self {
        Self { hidden: 10 }
    }
}

/// Index of the update gate `z`.
pub(crate) const Z: usize = 0;
/// Index of the reset (forget) gate `f`.
pub(crate) const FG: usize = 1;
/// Index of the candidate `r`.
pub(crate) const R: usize = 2;

/// A GRU plant model; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Gru {
    pub(super) config: GruConfig,
    pub(super) base: ModelBase,
}

impl Gru {
    /// The model's size.
    pub fn config(&self) -> &GruConfig {
        &self.config
    }

    /// Number of units.
    pub fn hidden(&self) -> usize {
        self.config.hidden
    }

    /// Number of parameters for the given sizes.
    pub fn param_count(config: &GruConfig, n_inputs: usize, n_outputs: usize) -> usize {
        gated_param_count(GruConfig::SHAPE.gates, [n_inputs, config.hidden, n_outputs])
    }

    /// A GRU with the given parameters.
    ///
    /// # Errors
    /// [`ModelError`] if a size is zero or `theta` has the wrong length or
    /// non-finite entries.
    pub fn from_params(
        config: GruConfig,
        n_inputs: usize,
        n_outputs: usize,
        theta: &[f64],
    ) -> Result<Self, ModelError> {
        Ok(Self { config, base: ModelBase::with_params(&config, n_inputs, n_outputs, theta)? })
    }

    /// A randomly initialised GRU: weights uniform in `±1/sqrt(fan_in)`,
    /// biases zero.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] if a size is zero.
    pub fn new(config: GruConfig, n_inputs: usize, n_outputs: usize, seed: u64) -> Result<Self, ModelError> {
        let mut model = Self { config, base: ModelBase::zeros(&config, n_inputs, n_outputs)? };
        draw_gated_weights(&mut model, seed);
        Ok(model)
    }

    /// Pre-activation of unit `i` of `gate` with recurrent argument `s`.
    #[inline]
    fn pre(&self, gate: usize, i: usize, u: &[f64], s: &[f64]) -> f64 {
        let (nu, nh, t) = (self.base.n_inputs, self.config.hidden, &self.base.theta);
        let w = self.w(gate) + i * nu;
        let r = self.u(gate) + i * nh;
        t[self.b(gate) + i] + dot(&t[w..w + nu], u) + dot(&t[r..r + nh], s)
    }

    /// One step; stores `[z, f, r, f∘x]` (4 x hidden) in `cache`.
    fn forward(&self, x: &[f64], u: &[f64], x_next: &mut [f64], cache: &mut [f64]) {
        let nh = self.config.hidden;
        let x = &x[..nh];
        let u = &u[..self.base.n_inputs];
        let (zf, rest) = cache[..4 * nh].split_at_mut(2 * nh);
        let (r, fx) = rest.split_at_mut(nh);
        for i in 0..nh {
            zf[i] = sigmoid(self.pre(Z, i, u, x));
            let f = sigmoid(self.pre(FG, i, u, x));
            zf[nh + i] = f;
            fx[i] = f * x[i];
        }
        for i in 0..nh {
            r[i] = tanh(self.pre(R, i, u, fx));
            x_next[i] = zf[i] * x[i] + (1.0 - zf[i]) * r[i];
        }
    }

    /// δISS residual (Bonassi, Farina, Scattolini 2021), ∞-norms:
    /// `‖U_r‖ (¼‖U_f‖ + σ̄_f) + ¼ (1 + φ̄_r) / (1 − σ̄_z) ‖U_z‖ − 1`.
    fn delta_iss_residual(&self) -> f64 {
        let nh = self.config.hidden;
        let t = &self.base.theta;
        let bound = |g: usize| self.gate_bound(t, g);
        let norm_u = |g: usize| inf_norm(&t[self.u(g)..self.b(g)], nh);
        let sz = sigmoid(bound(Z));
        let sf = sigmoid(bound(FG));
        let phi_r = bound(R).tanh();
        norm_u(R) * (0.25 * norm_u(FG) + sf) + 0.25 * (1.0 + phi_r) / (1.0 - sz) * norm_u(Z) - 1.0
    }
}

impl GatedLayout for Gru {
    const GATES: usize = GruConfig::SHAPE.gates;

    fn sizes(&self) -> [usize; 3] {
        [self.base.n_inputs, self.config.hidden, self.base.n_outputs]
    }
}

impl Equations for Gru {
    fn readout(&self, x: &[f64], y: &mut [f64]) {
        self.gated_readout(&self.base.theta, &x[..self.config.hidden], y);
    }
    fn cache_len(&self) -> usize {
        4 * self.config.hidden
    }
    fn step_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], cache: &mut [f64]) {
        self.forward(x, u, x_next, cache);
    }

    fn step_jacobians(&self, x: &[f64], u: &[f64]) -> StateJacobians {
        let (nu, nh, ny) = (self.base.n_inputs, self.config.hidden, self.base.n_outputs);
        let mut cache = vec![0.0; 4 * nh];
        let mut x_next = vec![0.0; nh];
        self.forward(x, u, &mut x_next, &mut cache);
        let t = &self.base.theta;
        let block = |off: usize, cols: usize| to_matrix(&t[off..off + nh * cols], nh, cols);
        let (z, f, r) = (&cache[..nh], &cache[nh..2 * nh], &cache[2 * nh..3 * nh]);
        // d(f∘x)/dx = diag(f) + diag(x∘f') U_f, d(f∘x)/du = diag(x∘f') W_f.
        let xfp = DMatrix::from_fn(nh, 1, |l, _| x[l] * f[l] * (1.0 - f[l]));
        let mut dfx_dx = block(self.u(FG), nh);
        let mut dfx_du = block(self.w(FG), nu);
        for l in 0..nh {
            dfx_dx.row_mut(l).scale_mut(xfp[l]);
            dfx_du.row_mut(l).scale_mut(xfp[l]);
            dfx_dx[(l, l)] += f[l];
        }
        let ur = block(self.u(R), nh);
        let mut a = block(self.u(Z), nh);
        let mut b = block(self.w(Z), nu);
        let mut ra = &ur * dfx_dx;
        let mut rb = block(self.w(R), nu) + &ur * dfx_du;
        for i in 0..nh {
            let kz = (x[i] - r[i]) * z[i] * (1.0 - z[i]);
            let kr = (1.0 - z[i]) * (1.0 - r[i] * r[i]);
            a.row_mut(i).scale_mut(kz);
            b.row_mut(i).scale_mut(kz);
            ra.row_mut(i).scale_mut(kr);
            rb.row_mut(i).scale_mut(kr);
            a[(i, i)] += z[i];
        }
        let cm = to_matrix(&t[self.uy()..self.uy() + ny * nh], ny, nh);
        StateJacobians { a: a + ra, b: b + rb, c: cm }
    }

    fn base(&self) -> &ModelBase {
        &self.base
    }
    fn base_mut(&mut self) -> &mut ModelBase {
        &mut self.base
    }
    fn stability(&self) -> Option<f64> {
        Some(self.delta_iss_residual())
    }
}
