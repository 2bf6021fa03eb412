//! Neural NARX: a feed-forward tanh network on a shift register of past data.
//!
//! The state is the last `lag` outputs and inputs, newest first,
//! `x_k = [y_{k-1}, …, y_{k-lag}, u_{k-1}, …, u_{k-lag}]`, the output is
//! `ŷ_k = g(x_k) = U₀ tanh(… tanh(W₁ x_k + b₁) …) + b₀`, and
//! `f(x, u)` shifts `(g(x), u)` into the register. In open loop the model thus
//! feeds back its own predictions; with measured data the state is known
//! exactly ([`Nnarx::state_from_history`]), which is why NNARX needs no
//! observer in the moving-horizon scheme.
//!
//! The current input `u_k` does not enter `ŷ_k` because `y_k` is measured
//! before `u_k` is applied.
//!
//! # Parameter layout
//! For each hidden layer in order: `W` (`width x fan_in`, row-major), `b`
//! (`width`); then the linear output layer `U₀` (`n_outputs x last width`,
//! row-major) and `b₀` (`n_outputs`). The first layer's `fan_in` is
//! `n_states = lag · (n_outputs + n_inputs)`.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::base::{ModelBase, SizeConfig};
use super::equations::Equations;
use super::error::{check_finite_len, sizes_ok, ModelError};
use super::init::{fan_in_scale, SplitMix64};
use super::linalg::{gemv_acc, spectral_norm, tanh, to_matrix, with_scratch};
use super::traits::{Family, StateJacobians};

fn default_lag() -> usize {
    3
}

fn default_hidden() -> Vec<usize> {
    vec![32]
}

/// Size of an NNARX model.
///
/// Defaults: `lag = 3` (enough memory for the second-order responses of the
/// benchmark without making the register long) and one hidden layer of 32
/// tanh units (the network must represent a static nonlinearity of 30
/// inputs for the paper's 6 inputs and 4 outputs).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NnarxConfig {
    /// Number of past samples kept in the state.
    #[serde(default = "default_lag")]
    pub lag: usize,
    /// Widths of the tanh hidden layers; empty gives a linear ARX model.
    #[serde(default = "default_hidden")]
    pub hidden: Vec<usize>,
}

impl Default for NnarxConfig {
    fn default() -> Self {
        Self { lag: default_lag(), hidden: default_hidden() }
    }
}

impl SizeConfig for NnarxConfig {
    const FAMILY: Family = Family::Nnarx;

    fn check(&self, n_inputs: usize, n_outputs: usize) -> Result<(), ModelError> {
        if !sizes_ok(&[self.lag, n_inputs, n_outputs]) || !sizes_ok(&self.hidden) {
            return Err(ModelError::InvalidConfig(format!(
                "nnarx needs lag, widths, n_inputs and n_outputs in 1..=MAX_DIMENSION (got lag {}, widths {:?}, {n_inputs}, {n_outputs})",
                self.lag, self.hidden
            )));
        }
        Ok(())
    }
    fn state_len(&self, n_inputs: usize, n_outputs: usize) -> usize {
        self.lag * (n_inputs + n_outputs)
    }
    fn param_len(&self, n_inputs: usize, n_outputs: usize) -> usize {
        build_layers(self, n_inputs, n_outputs).iter().map(|l| l.rows * l.cols + l.rows).sum()
    }
}

/// Offsets and shape of one dense layer in Θ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Layer {
    pub w: usize,
    pub b: usize,
    pub rows: usize,
    pub cols: usize,
}

/// An NNARX plant model; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Nnarx {
    config: NnarxConfig,
    base: ModelBase,
    /// Hidden layers followed by the linear output layer.
    layers: Vec<Layer>,
}

fn build_layers(config: &NnarxConfig, n_inputs: usize, n_outputs: usize) -> Vec<Layer> {
    let mut layers = Vec::with_capacity(config.hidden.len() + 1);
    let mut cols = config.lag * (n_inputs + n_outputs);
    let mut offset = 0;
    for &rows in config.hidden.iter().chain(std::iter::once(&n_outputs)) {
        layers.push(Layer { w: offset, b: offset + rows * cols, rows, cols });
        offset += rows * cols + rows;
        cols = rows;
    }
    layers
}

impl Nnarx {
    /// Number of parameters for the given sizes.
    pub fn param_count(config: &NnarxConfig, n_inputs: usize, n_outputs: usize) -> usize {
        config.param_len(n_inputs, n_outputs)
    }

    /// A randomly initialised NNARX: weights uniform in `±1/sqrt(fan_in)`,
    /// biases zero.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] if a size is zero.
    pub fn new(
        config: NnarxConfig,
        n_inputs: usize,
        n_outputs: usize,
        seed: u64,
    ) -> Result<Self, ModelError> {
        let base = ModelBase::zeros(&config, n_inputs, n_outputs)?;
        let mut model = Self::with_base(config, base);
        let mut rng = SplitMix64::new(seed);
        for l in &model.layers {
            rng.fill_symmetric(&mut model.base.theta[l.w..l.b], fan_in_scale(l.cols));
        }
        Ok(model)
    }

    /// An NNARX with the given parameters.
    ///
    /// # Errors
    /// [`ModelError`] if a size is zero or `theta` has the wrong length or
    /// non-finite entries.
    pub fn from_params(
        config: NnarxConfig,
        n_inputs: usize,
        n_outputs: usize,
        theta: &[f64],
    ) -> Result<Self, ModelError> {
        let base = ModelBase::with_params(&config, n_inputs, n_outputs, theta)?;
        Ok(Self::with_base(config, base))
    }

    fn with_base(config: NnarxConfig, base: ModelBase) -> Self {
        let layers = build_layers(&config, base.n_inputs, base.n_outputs);
        Self { config, base, layers }
    }

    /// The model's size.
    pub fn config(&self) -> &NnarxConfig {
        &self.config
    }

    /// Builds the state from measured data: the last `lag` outputs and the
    /// last `lag` inputs, each in chronological order (oldest first, most
    /// recent last, row-major), as they come out of a recorded sequence.
    ///
    /// # Errors
    /// [`ModelError`] if a slice is not `lag` samples long or not finite.
    pub fn state_from_history(
        &self,
        past_outputs: &[f64],
        past_inputs: &[f64],
    ) -> Result<Vec<f64>, ModelError> {
        let (lag, nu, ny) = (self.config.lag, self.base.n_inputs, self.base.n_outputs);
        check_finite_len("past outputs", past_outputs, lag * ny)?;
        check_finite_len("past inputs", past_inputs, lag * nu)?;
        let mut x = Vec::with_capacity(lag * (ny + nu));
        for y in past_outputs.chunks_exact(ny).rev() {
            x.extend_from_slice(y);
        }
        for u in past_inputs.chunks_exact(nu).rev() {
            x.extend_from_slice(u);
        }
        Ok(x)
    }

    pub(crate) fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Total width of the hidden layers (the per-step cache).
    pub(crate) fn hidden_total(&self) -> usize {
        self.config.hidden.iter().sum()
    }

    /// Largest layer width, including the output layer.
    pub(crate) fn max_width(&self) -> usize {
        self.layers.iter().map(|l| l.rows).max().unwrap_or(0)
    }

    /// `y = g(x)`, storing the hidden activations in `acts`.
    pub(crate) fn network(&self, x: &[f64], acts: &mut [f64], y: &mut [f64]) {
        let nx = self.base.n_states;
        let mut off = 0;
        let (hidden, out) = self.layers.split_at(self.layers.len() - 1);
        for (l, layer) in hidden.iter().enumerate() {
            let (prev, rest) = acts.split_at_mut(off);
            let input: &[f64] = if l == 0 { &x[..nx] } else { &prev[off - layer.cols..] };
            let a = &mut rest[..layer.rows];
            a.copy_from_slice(&self.base.theta[layer.b..layer.b + layer.rows]);
            gemv_acc(&self.base.theta[layer.w..layer.b], input, a);
            for v in a.iter_mut() {
                *v = tanh(*v);
            }
            off += layer.rows;
        }
        let last = &out[0];
        let input: &[f64] = if hidden.is_empty() { &x[..nx] } else { &acts[off - last.cols..off] };
        let y = &mut y[..self.base.n_outputs];
        y.copy_from_slice(&self.base.theta[last.b..last.b + last.rows]);
        gemv_acc(&self.base.theta[last.w..last.b], input, y);
    }

    /// Shift register update given the new output `y = g(x)`.
    pub(crate) fn shift(&self, x: &[f64], u: &[f64], y: &[f64], x_next: &mut [f64]) {
        let (lag, nu, ny) = (self.config.lag, self.base.n_inputs, self.base.n_outputs);
        let yb = lag * ny;
        x_next[..ny].copy_from_slice(&y[..ny]);
        x_next[ny..yb].copy_from_slice(&x[..yb - ny]);
        x_next[yb..yb + nu].copy_from_slice(&u[..nu]);
        x_next[yb + nu..yb + lag * nu].copy_from_slice(&x[yb..yb + (lag - 1) * nu]);
    }

    /// `∏ ‖W_l‖₂ · ‖U₀‖₂ − 1/√lag` (tanh has Lipschitz constant 1).
    fn delta_iss_residual(&self) -> f64 {
        let product: f64 =
            self.layers.iter().map(|l| spectral_norm(&self.base.theta[l.w..l.b], l.rows, l.cols)).product();
        product - 1.0 / (self.config.lag as f64).sqrt()
    }
}

impl Equations for Nnarx {
    /// The hidden activations, then the output `g(x)` that the step shifts in.
    fn cache_len(&self) -> usize {
        self.hidden_total() + self.base.n_outputs
    }
    fn step_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], cache: &mut [f64]) {
        let (acts, y) = cache.split_at_mut(self.hidden_total());
        self.network(x, acts, y);
        self.shift(x, u, y, x_next);
    }
    fn forward_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], y: &mut [f64], cache: &mut [f64]) {
        self.network(x, cache, y);
        self.shift(x, u, y, x_next);
    }
    fn readout(&self, x: &[f64], y: &mut [f64]) {
        with_scratch(self.hidden_total(), |acts| self.network(x, acts, y));
    }

    fn step_jacobians(&self, x: &[f64], _u: &[f64]) -> StateJacobians {
        let base = &self.base;
        let (lag, nu, ny, nx) = (self.config.lag, base.n_inputs, base.n_outputs, base.n_states);
        let mut acts = vec![0.0; self.hidden_total()];
        let mut y = vec![0.0; ny];
        self.network(x, &mut acts, &mut y);
        // C = U₀ D_L W_L … D_1 W_1 with D_l = diag(1 − a_l²).
        let mut jac = DMatrix::identity(nx, nx);
        let mut off = 0;
        let (hidden, out) = self.layers.split_at(self.layers.len() - 1);
        for layer in hidden {
            let w = to_matrix(&self.base.theta[layer.w..layer.b], layer.rows, layer.cols);
            jac = w * jac;
            for r in 0..layer.rows {
                let a = acts[off + r];
                jac.row_mut(r).scale_mut(1.0 - a * a);
            }
            off += layer.rows;
        }
        let last = &out[0];
        let c = to_matrix(&self.base.theta[last.w..last.b], last.rows, last.cols) * jac;
        let yb = lag * ny;
        let mut a = DMatrix::zeros(nx, nx);
        a.rows_mut(0, ny).copy_from(&c);
        for r in 0..yb - ny {
            a[(ny + r, r)] = 1.0;
        }
        for r in 0..(lag - 1) * nu {
            a[(yb + nu + r, yb + r)] = 1.0;
        }
        let mut b = DMatrix::zeros(nx, nu);
        for j in 0..nu {
            b[(yb + j, j)] = 1.0;
        }
        StateJacobians { a, b, c }
    }

    fn stability(&self) -> Option<f64> {
        Some(self.delta_iss_residual())
    }
    fn base(&self) -> &ModelBase {
        &self.base
    }
    fn base_mut(&mut self) -> &mut ModelBase {
        &mut self.base
    }
}
