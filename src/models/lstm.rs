//! Single-layer LSTM with a linear readout (Terzi et al. 2021 state-space form).
//!
//! The state is `χ = [c; h]`:
//! `c⁺ = f∘c + i∘tanh(W_c u + U_c h + b_c)`, `h⁺ = o∘tanh(c⁺)`,
//! `g = σ(W_g u + U_g h + b_g)` for the gates `g ∈ {f, i, o}`, and
//! `y = U_y h + b_y`. One bias per gate keeps the weight count at the paper's
//! 724 for 10 units, 6 inputs and 4 outputs, and is what the δISS bounds use.
//!
//! # Parameter layout
//! For each gate in the order `f, i, o, c`: `W` (`hidden x n_inputs`,
//! row-major), `U` (`hidden x hidden`, row-major), `b` (`hidden`); then `U_y`
//! (`n_outputs x hidden`, row-major) and `b_y` (`n_outputs`).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::base::ModelBase;
use super::equations::Equations;
use super::gated::{draw_gated_weights, gated_param_count, GatedConfig, GatedLayout, GatedShape};
use super::linalg::{gemv_acc, sigmoid, spectral_norm, tanh};
use super::traits::{Family, StateJacobians};
use super::ModelError;

/// Index of the forget gate in the parameter layout.
pub(crate) const F: usize = 0;
/// Index of the input gate.
pub(crate) const I: usize = 1;
/// Index of the output gate.
pub(crate) const O: usize = 2;
/// Index of the candidate (cell input).
pub(crate) const C: usize = 3;

/// What the forward step cached for unit `i`: the gates `f`, `i`, `o`, the
/// candidate `c̃` and `tanh(c⁺)`.
pub(crate) fn cached_unit(cache: &[f64], nh: usize, i: usize) -> [f64; 5] {
    std::array::from_fn(|row| cache[row * nh + i])
}

/// Size of an LSTM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LstmConfig {
    /// Number of units (the paper uses 10).
    pub hidden: usize,
}

impl Default for LstmConfig {
    fn default() -> Self {
        Self { hidden: 10 }
    }
}

impl GatedConfig for LstmConfig {
    const SHAPE: GatedShape = GatedShape { family: Family::Lstm, gates: 4, states_per_unit: 2 };
    fn hidden(&self) -> usize {
        self.hidden
    }
}

/// An LSTM plant model; see the module documentation for the equations and
/// the parameter layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Lstm {
    pub(super) config: LstmConfig,
    pub(super) base: ModelBase,
}

impl Lstm {
    /// Number of parameters for the given sizes.
    pub fn param_count(config: &LstmConfig, n_inputs: usize, n_outputs: usize) -> usize {
        gated_param_count(LstmConfig::SHAPE.gates, [n_inputs, config.hidden, n_outputs])
    }

    /// A randomly initialised LSTM: weights uniform in `±1/sqrt(fan_in)`,
    /// biases zero except the forget gate's `+1`, which makes the cell
    /// remember by default and helps early training.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] if a size is zero.
    pub fn new(config: LstmConfig, n_inputs: usize, n_outputs: usize, seed: u64) -> Result<Self, ModelError> {
        let mut model = Self { config, base: ModelBase::zeros(&config, n_inputs, n_outputs)? };
        draw_gated_weights(&mut model, seed);
        let bf = model.b(F);
        model.base.theta[bf..bf + config.hidden].fill(1.0);
        Ok(model)
    }

    /// An LSTM with the given parameters.
    ///
    /// # Errors
    /// [`ModelError`] if a size is zero or `theta` has the wrong length or
    /// non-finite entries.
    pub fn from_params(
        config: LstmConfig,
        n_inputs: usize,
        n_outputs: usize,
        theta: &[f64],
    ) -> Result<Self, ModelError> {
        Ok(Self { config, base: ModelBase::with_params(&config, n_inputs, n_outputs, theta)? })
    }

    /// The model's size.
    pub fn config(&self) -> &LstmConfig {
        &self.config
    }

    /// Number of units.
    pub fn hidden(&self) -> usize {
        self.config.hidden
    }

    /// One step; stores `[f, i, o, c̃, tanh(c⁺)]` (5 x hidden) in `cache`.
    fn forward(&self, x: &[f64], u: &[f64], x_next: &mut [f64], cache: &mut [f64]) {
        let nh = self.config.hidden;
        let (c, h) = x[..2 * nh].split_at(nh);
        let u = &u[..self.base.n_inputs];
        let t = &self.base.theta;
        let cache = &mut cache[..5 * nh];
        for gate in [F, I, O, C] {
            let a = &mut cache[gate * nh..(gate + 1) * nh];
            let (w, r, b) = (self.w(gate), self.u(gate), self.b(gate));
            a.copy_from_slice(&t[b..b + nh]);
            gemv_acc(&t[w..r], u, a);
            gemv_acc(&t[r..b], h, a);
        }
        self.activate(c, cache, x_next);
    }

    /// Second half of a step: `cache[..4 hidden]` holds the gate
    /// pre-activations on entry; applies the nonlinearities in place, writes
    /// `tanh(c⁺)` behind them and the new state into `x_next`.
    pub(crate) fn activate(&self, c: &[f64], cache: &mut [f64], x_next: &mut [f64]) {
        let nh = self.config.hidden;
        let (gates, tc) = cache[..5 * nh].split_at_mut(4 * nh);
        for v in &mut gates[..3 * nh] {
            *v = sigmoid(*v);
        }
        for v in &mut gates[3 * nh..] {
            *v = tanh(*v);
        }
        let (x_c, x_h) = x_next[..2 * nh].split_at_mut(nh);
        for i in 0..nh {
            let (f, ig, o, ct) = (gates[i], gates[nh + i], gates[2 * nh + i], gates[3 * nh + i]);
            let cn = f * c[i] + ig * ct;
            let t = tanh(cn);
            x_c[i] = cn;
            x_h[i] = o * t;
            tc[i] = t;
        }
    }

    /// δISS residual of Terzi et al. 2021: `ρ(A_δ) < 1` written as
    /// `−1 + σ̄_f + σ̄_o α + ¼ φ̄ ‖U_o‖₂ (1 − σ̄_f)` (negative = holds).
    pub(crate) fn delta_iss_residual(&self) -> f64 {
        let nh = self.config.hidden;
        let t = &self.base.theta;
        let bound = |g: usize| self.gate_bound(t, g);
        let norm_u = |g: usize| spectral_norm(&t[self.u(g)..self.b(g)], nh, nh);
        let sf = sigmoid(bound(F));
        let si = sigmoid(bound(I));
        let so = sigmoid(bound(O));
        let phi_c = bound(C).tanh();
        let phi = (si * phi_c / (1.0 - sf)).tanh();
        let alpha = 0.25 * norm_u(F) * si * phi_c / (1.0 - sf) + si * norm_u(C) + 0.25 * norm_u(I) * phi_c;
        let uo = norm_u(O);
        -1.0 + sf + so * alpha + 0.25 * phi * uo - 0.25 * sf * phi * uo
    }
}

impl GatedLayout for Lstm {
    const GATES: usize = LstmConfig::SHAPE.gates;

    fn sizes(&self) -> [usize; 3] {
        [self.base.n_inputs, self.config.hidden, self.base.n_outputs]
    }
}

impl Equations for Lstm {
    fn step_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], cache: &mut [f64]) {
        self.forward(x, u, x_next, cache);
    }
    fn cache_len(&self) -> usize {
        5 * self.config.hidden
    }
    fn readout(&self, x: &[f64], y: &mut [f64]) {
        let nh = self.config.hidden;
        self.gated_readout(&self.base.theta, &x[nh..2 * nh], y);
    }

    fn step_jacobians(&self, x: &[f64], u: &[f64]) -> StateJacobians {
        let (nu, nh, ny) = (self.base.n_inputs, self.config.hidden, self.base.n_outputs);
        let mut cache = vec![0.0; 5 * nh];
        let mut x_next = vec![0.0; 2 * nh];
        self.forward(x, u, &mut x_next, &mut cache);
        let c = &x[..nh];
        let t = &self.base.theta;
        let mut a = DMatrix::zeros(2 * nh, 2 * nh);
        let mut b = DMatrix::zeros(2 * nh, nu);
        for i in 0..nh {
            let [f, ig, o, ct, tc] = cached_unit(&cache, nh, i);
            // Sensitivities of c⁺_i to each gate pre-activation.
            let kf = c[i] * f * (1.0 - f);
            let ki = ct * ig * (1.0 - ig);
            let kc = ig * (1.0 - ct * ct);
            let ko = tc * o * (1.0 - o);
            let dh_dc = o * (1.0 - tc * tc);
            let blocks = [(F, kf), (I, ki), (C, kc)];
            for j in 0..nh {
                let dc: f64 = blocks.iter().map(|&(g, k)| k * t[self.u(g) + i * nh + j]).sum();
                a[(i, nh + j)] = dc;
                a[(nh + i, nh + j)] = ko * t[self.u(O) + i * nh + j] + dh_dc * dc;
            }
            for j in 0..nu {
                let dc: f64 = blocks.iter().map(|&(g, k)| k * t[self.w(g) + i * nu + j]).sum();
                b[(i, j)] = dc;
                b[(nh + i, j)] = ko * t[self.w(O) + i * nu + j] + dh_dc * dc;
            }
            a[(i, i)] = f;
            a[(nh + i, i)] = dh_dc * f;
        }
        let mut cm = DMatrix::zeros(ny, 2 * nh);
        for j in 0..ny {
            for i in 0..nh {
                cm[(j, nh + i)] = t[self.uy() + j * nh + i];
            }
        }
        StateJacobians { a, b, c: cm }
    }

    fn stability(&self) -> Option<f64> {
        Some(self.delta_iss_residual())
    }
    fn stability_gradient(&self) -> Option<Vec<f64>> {
        Some(self.delta_iss_gradient())
    }

    fn base_mut(&mut self) -> &mut ModelBase {
        &mut self.base
    }
    fn base(&self) -> &ModelBase {
        &self.base
    }
}
