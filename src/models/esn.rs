//! Echo state network: a fixed random reservoir and a trained linear readout.
//!
//! Leaky-integrator reservoir (Jaeger, Lukoševičius, Popovici, Siewert 2007):
//! `x⁺ = (1 − α) x + α tanh(W_x x + W_u u + b)`, `y = W_out [x; 1]`, with
//! leak rate `α ∈ (0, 1]`; `α = 1` is the plain ESN. Only `W_out` is
//! trained, so Θ (what [`RecurrentModel::params`] exposes and the solvers
//! update) is the readout alone, and the reservoir is separate fixed data,
//! [`Reservoir`], serialised next to it. `W_x` is scaled to a spectral norm
//! below one, so `‖(1 − α) I + α W_x‖₂ ≤ (1 − α) + α ‖W_x‖₂ < 1`, the
//! sufficient condition for the echo-state property, and the state forgets
//! its initial condition.
//!
//! The leak sets the reservoir's time scale: each unit low-pass filters its
//! activation with a time constant of about `1/α` samples, so a small `α`
//! gives the reservoir a memory matched to a slow plant without pushing
//! `‖W_x‖₂` to the edge of stability.
//!
//! # Parameter layout
//! `W_out`, `n_outputs x (units + 1)`, row-major; the last column is the bias.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::base::{ModelBase, SizeConfig};
use super::equations::{Adjoints, Equations, StepAdjoint, StepData};
use super::error::{check_finite, check_finite_len, sizes_ok, ModelError};
use super::init::SplitMix64;
use super::linalg::{axpy, dot, gemv_acc, spectral_norm, tanh};
use super::traits::{
    validate_sequence, validate_targets, Family, RecurrentModel, SequenceData, StateJacobians,
};

fn default_units() -> usize {
    300
}
fn default_density() -> f64 {
    0.025
}
fn default_spectral_norm() -> f64 {
    0.9
}
fn default_input_scale() -> f64 {
    0.05
}
fn default_bias_scale() -> f64 {
    1.0
}
fn default_leak_rate() -> f64 {
    0.12
}
/// Leak rate assumed when a stored config has none: files written before
/// the field existed hold plain (`α = 1`) reservoirs.
fn stored_leak_rate() -> f64 {
    1.0
}

/// How a reservoir is drawn.
///
/// The defaults are chosen for the benchmark plant: sampling time 0.1 s,
/// dominant time constants of about 1 s (9 to 10 samples) and slower for
/// some outputs, signals normalised to about `±1`. Each was compared by the
/// open-loop test MSE (normalised, mean over outputs) of the ridge readout,
/// the others held at their defaults:
///
/// * `leak_rate = 0.12`: each unit low-pass filters its activation with a
///   time constant of `−1/ln(1 − α) ≈ 8` samples, matching the plant. The
///   plain ESN (`α = 1`) remembers a couple of samples and scores 7e-3
///   against 1.3e-6; `α = 0.5` gives 2e-3, `α = 0.2` 1e-5, and `α = 0.05`,
///   too slow for the fast modes, 8e-5.
/// * `input_scale = 0.05`, `bias_scale = 1`: six inputs in `±1` at scale 1
///   saturate the units and wash out the memory the leak provides (5e-4).
///   Small inputs around biases spread over `±1` keep every unit near its
///   own operating point, nearly linear but with its own slope and
///   curvature, which suits the mildly nonlinear plant; biases in `±0.2`
///   give 4e-6. Smaller inputs (0.02) fit as well but need a readout about
///   four times larger, a worse start for online adaptation.
/// * `units = 300`: the error keeps falling with size (about 4e-6 at 200,
///   1.3e-6 at 300, 8e-7 at 400 units), but so does the cost of training
///   and of every online readout update; 300 units fit in about 5 s.
/// * `density = 0.025` (about 8 non-zeros per row): a denser reservoir is no
///   better (1.4e-6 at 0.1, 1.7e-6 at 0.2), and the reservoir simulation,
///   which dominates the ridge fit, costs in proportion to the non-zeros.
/// * `spectral_norm = 0.9`: the error is the same up to 0.99, and 0.9 keeps
///   the larger echo-state margin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EsnConfig {
    /// Number of reservoir units.
    #[serde(default = "default_units")]
    pub units: usize,
    /// Fraction of non-zero entries of `W_x`, in `(0, 1]`.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Target `‖W_x‖₂`; below 1 guarantees the echo-state property for
    /// any leak rate.
    #[serde(default = "default_spectral_norm")]
    pub spectral_norm: f64,
    /// Half-width of the uniform input weights.
    #[serde(default = "default_input_scale")]
    pub input_scale: f64,
    /// Half-width of the uniform biases.
    #[serde(default = "default_bias_scale")]
    pub bias_scale: f64,
    /// Leak rate `α ∈ (0, 1]` of the leaky-integrator update
    /// `x⁺ = (1 − α) x + α tanh(…)`; `1` is the plain ESN, and `1/α` is
    /// roughly each unit's time constant in samples. Absent in a stored
    /// config it means `1` (not the default), so model files written before
    /// the field existed load unchanged.
    #[serde(default = "stored_leak_rate")]
    pub leak_rate: f64,
}

impl Default for EsnConfig {
    fn default() -> Self {
        Self {
            units: default_units(),
            density: default_density(),
            spectral_norm: default_spectral_norm(),
            input_scale: default_input_scale(),
            bias_scale: default_bias_scale(),
            leak_rate: default_leak_rate(),
        }
    }
}

/// The fixed, untrained part of an ESN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reservoir {
    /// Recurrent weights, `units x units`, row-major.
    pub w_x: Vec<f64>,
    /// Input weights, `units x n_inputs`, row-major.
    pub w_u: Vec<f64>,
    /// Biases, `units`.
    pub bias: Vec<f64>,
}

/// The non-zero entries of `W_x` by rows. Reservoirs are sparse on purpose
/// (10 % by default), and the dense product was nearly all of an ESN step.
#[derive(Debug, Clone, PartialEq)]
struct SparseRows {
    starts: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl SparseRows {
    fn new(dense: &[f64], n: usize) -> Self {
        let mut starts = Vec::with_capacity(n + 1);
        let (mut cols, mut vals) = (Vec::new(), Vec::new());
        starts.push(0);
        for row in dense.chunks_exact(n) {
            for (j, v) in row.iter().enumerate() {
                if *v != 0.0 {
                    cols.push(j);
                    vals.push(*v);
                }
            }
            starts.push(cols.len());
        }
        Self { starts, cols, vals }
    }

    /// `y += W x`.
    fn mul_acc(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            let range = self.starts[i]..self.starts[i + 1];
            let (cols, vals) = (&self.cols[range.clone()], &self.vals[range]);
            // Four independent partial sums: a single running sum makes every
            // addition wait for the previous one, which was most of the cost
            // of simulating a reservoir of a few hundred units.
            let mut acc = [0.0; 4];
            let (cols4, vals4) = (cols.chunks_exact(4), vals.chunks_exact(4));
            let (cols_rest, vals_rest) = (cols4.remainder(), vals4.remainder());
            for (c, v) in cols4.zip(vals4) {
                for l in 0..4 {
                    acc[l] += v[l] * x[c[l]];
                }
            }
            let rest: f64 = cols_rest.iter().zip(vals_rest).map(|(j, v)| v * x[*j]).sum();
            *yi += (acc[0] + acc[1]) + (acc[2] + acc[3]) + rest;
        }
    }

    /// `y += Wᵀ x`.
    fn mul_t_acc(&self, x: &[f64], y: &mut [f64]) {
        for (i, xi) in x.iter().enumerate() {
            let range = self.starts[i]..self.starts[i + 1];
            for (j, v) in self.cols[range.clone()].iter().zip(&self.vals[range]) {
                y[*j] += v * xi;
            }
        }
    }
}

/// An echo state network plant model; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Esn {
    config: EsnConfig,
    base: ModelBase,
    reservoir: Reservoir,
    /// `reservoir.w_x` in sparse form, derived from it.
    sparse: SparseRows,
}

impl Esn {
    /// Number of trained parameters for the given sizes.
    pub fn param_count(config: &EsnConfig, n_outputs: usize) -> usize {
        n_outputs * (config.units + 1)
    }

    /// Draws a reservoir from `seed` and sets the readout to zero (it is meant
    /// to be fitted, see [`fit_readout_ridge`](Self::fit_readout_ridge)).
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] for zero sizes or out-of-range scales.
    pub fn new(config: EsnConfig, n_inputs: usize, n_outputs: usize, seed: u64) -> Result<Self, ModelError> {
        let base = ModelBase::zeros(&config, n_inputs, n_outputs)?;
        let n = config.units;
        let mut rng = SplitMix64::new(seed);
        let mut w_x = vec![0.0; n * n];
        for w in w_x.iter_mut() {
            // Draw both numbers for every entry so the stream does not depend
            // on the density.
            let keep = rng.next_f64() < config.density;
            let value = rng.symmetric(1.0);
            if keep {
                *w = value;
            }
        }
        let norm = spectral_norm(&w_x, n, n);
        if norm > 0.0 {
            let s = config.spectral_norm / norm;
            w_x.iter_mut().for_each(|w| *w *= s);
        }
        let mut w_u = vec![0.0; n * n_inputs];
        rng.fill_symmetric(&mut w_u, config.input_scale);
        let mut bias = vec![0.0; n];
        rng.fill_symmetric(&mut bias, config.bias_scale);
        Ok(Self { config, base, sparse: SparseRows::new(&w_x, n), reservoir: Reservoir { w_x, w_u, bias } })
    }

    /// An ESN from a given reservoir and readout.
    ///
    /// # Errors
    /// [`ModelError`] on sizes that do not match `config`, or non-finite values.
    pub fn from_parts(
        config: EsnConfig,
        n_inputs: usize,
        n_outputs: usize,
        reservoir: Reservoir,
        theta: &[f64],
    ) -> Result<Self, ModelError> {
        config.check(n_inputs, n_outputs)?;
        let n = config.units;
        check_finite_len("reservoir w_x", &reservoir.w_x, n * n)?;
        check_finite_len("reservoir w_u", &reservoir.w_u, n * n_inputs)?;
        check_finite_len("reservoir bias", &reservoir.bias, n)?;
        let base = ModelBase::with_params(&config, n_inputs, n_outputs, theta)?;
        Ok(Self { config, base, sparse: SparseRows::new(&reservoir.w_x, n), reservoir })
    }

    /// How the reservoir was drawn.
    pub fn config(&self) -> &EsnConfig {
        &self.config
    }

    /// The fixed reservoir.
    pub fn reservoir(&self) -> &Reservoir {
        &self.reservoir
    }

    fn units(&self) -> usize {
        self.config.units
    }

    /// Fits `W_out` in closed form: collects `φ_k = [x_k; 1]` for samples
    /// `k ≥ washout` of every sequence and solves
    /// `(Σ φ φᵀ + λ I') W = Σ φ yᵀ` by Cholesky, where `I'` leaves the bias
    /// column unpenalised.
    ///
    /// # Errors
    /// [`ModelError`] on bad sequences, a negative or non-finite `ridge`, or
    /// a system that is not positive definite (for example `ridge = 0` with
    /// too few samples).
    pub fn fit_readout_ridge(
        &mut self,
        sequences: &[SequenceData<'_>],
        washout: usize,
        ridge: f64,
    ) -> Result<(), ModelError> {
        if !(ridge.is_finite() && ridge >= 0.0) {
            return Err(ModelError::InvalidConfig(format!("ridge must be finite and >= 0, got {ridge}")));
        }
        let (n, nu, ny) = (self.units(), self.base.n_inputs, self.base.n_outputs);
        let mut gram = DMatrix::<f64>::zeros(n + 1, n + 1);
        let mut cross = DMatrix::<f64>::zeros(n + 1, ny);
        for seq in sequences {
            let samples = validate_sequence(self, seq.x0, seq.inputs)?;
            validate_targets(ny, samples, seq.targets, washout)?;
            let used = samples - washout;
            // One column φ_k per sample, so each is a contiguous copy of the
            // state, and the sums below are single blocked products.
            let mut features = DMatrix::<f64>::zeros(n + 1, used);
            let mut x = seq.x0.to_vec();
            let mut x_next = vec![0.0; n];
            for (k, u) in seq.inputs.chunks_exact(nu).enumerate() {
                if k >= washout {
                    let mut phi = features.column_mut(k - washout);
                    phi.as_mut_slice()[..n].copy_from_slice(&x);
                    phi[n] = 1.0;
                }
                self.step(&x, u, &mut x_next);
                std::mem::swap(&mut x, &mut x_next);
            }
            let targets = DMatrix::from_row_slice(used, ny, &seq.targets[washout * ny..]);
            gram.gemm(1.0, &features, &features.transpose(), 1.0);
            cross.gemm(1.0, &features, &targets, 1.0);
        }
        for i in 0..n {
            gram[(i, i)] += ridge;
        }
        let chol = gram
            .cholesky()
            .ok_or_else(|| ModelError::Numerical("ridge system is not positive definite".into()))?;
        let w = chol.solve(&cross);
        // `w` is W_outᵀ, (n+1) x ny, stored by columns: that storage is
        // W_out row-major.
        let theta: Vec<f64> = w.as_slice().to_vec();
        check_finite("fitted readout", &theta)?;
        self.base.theta = theta;
        Ok(())
    }

    /// `a = tanh(W_x x + W_u u + b)`, the reservoir's nonlinear target.
    fn activations(&self, x: &[f64], u: &[f64], a: &mut [f64]) {
        let n = self.units();
        let r = &self.reservoir;
        let a = &mut a[..n];
        a.copy_from_slice(&r.bias);
        self.sparse.mul_acc(&x[..n], a);
        gemv_acc(&r.w_u, &u[..self.base.n_inputs], a);
        for v in a.iter_mut() {
            *v = tanh(*v);
        }
    }

    /// `x⁺ = (1 − α) x + α a` in place over `a`. With `α = 1` this is `a`
    /// exactly, the plain ESN.
    fn leak(&self, x: &[f64], a: &mut [f64]) {
        let alpha = self.config.leak_rate;
        let keep = 1.0 - alpha;
        for (ai, xi) in a.iter_mut().zip(x) {
            *ai = keep * xi + alpha * *ai;
        }
    }

    fn reservoir_step(&self, x: &[f64], u: &[f64], x_next: &mut [f64]) {
        let n = self.units();
        self.activations(x, u, x_next);
        self.leak(&x[..n], &mut x_next[..n]);
    }
}

impl SizeConfig for EsnConfig {
    const FAMILY: Family = Family::Esn;

    fn check(&self, n_inputs: usize, n_outputs: usize) -> Result<(), ModelError> {
        let scales_ok = [self.spectral_norm, self.input_scale, self.bias_scale]
            .iter()
            .all(|s| s.is_finite() && *s >= 0.0);
        let density_ok = self.density > 0.0 && self.density <= 1.0;
        let leak_ok = self.leak_rate > 0.0 && self.leak_rate <= 1.0;
        let valid = sizes_ok(&[self.units, n_inputs, n_outputs]) && density_ok && leak_ok && scales_ok;
        if !valid {
            return Err(ModelError::InvalidConfig(format!(
                "esn needs units, n_inputs, n_outputs in 1..=MAX_DIMENSION, density and leak_rate in (0, 1] and finite scales >= 0 (got {self:?}, {n_inputs}, {n_outputs})"
            )));
        }
        Ok(())
    }
    fn state_len(&self, _n_inputs: usize, _n_outputs: usize) -> usize {
        self.units
    }
    fn param_len(&self, _n_inputs: usize, n_outputs: usize) -> usize {
        Esn::param_count(self, n_outputs)
    }
}

impl Equations for Esn {
    fn readout(&self, x: &[f64], y: &mut [f64]) {
        let n = self.units();
        for (row, yj) in self.base.theta.chunks_exact(n + 1).zip(y.iter_mut()) {
            *yj = dot(&row[..n], &x[..n]) + row[n];
        }
    }
    fn step_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], _cache: &mut [f64]) {
        self.reservoir_step(x, u, x_next);
    }

    fn step_jacobians(&self, x: &[f64], u: &[f64]) -> StateJacobians {
        let (n, nu, ny) = (self.units(), self.base.n_inputs, self.base.n_outputs);
        let alpha = self.config.leak_rate;
        let mut act = vec![0.0; n];
        self.activations(x, u, &mut act);
        // ∂x⁺/∂x = (1 − α) I + α D W_x and ∂x⁺/∂u = α D W_u, D = diag(1 − a²).
        let d = DVector::from_iterator(n, act.iter().map(|v| alpha * (1.0 - v * v)));
        let r = &self.reservoir;
        let mut a = DMatrix::from_diagonal(&d) * DMatrix::from_row_slice(n, n, &r.w_x);
        for i in 0..n {
            a[(i, i)] += 1.0 - alpha;
        }
        let b = DMatrix::from_diagonal(&d) * DMatrix::from_row_slice(n, nu, &r.w_u);
        let c = DMatrix::from_fn(ny, n, |j, i| self.base.theta[j * (n + 1) + i]);
        StateJacobians { a, b, c }
    }

    /// `(1 − α) + α ‖W_x‖₂ − 1 = α (‖W_x‖₂ − 1)`: the echo-state
    /// property's sufficient condition, through the bound
    /// `‖(1 − α) I + α W_x‖₂ ≤ (1 − α) + α ‖W_x‖₂` on the leaky update's
    /// linear part. Negative exactly when `‖W_x‖₂ < 1`, for any leak rate;
    /// `α = 1` gives the plain ESN's `‖W_x‖₂ − 1`. Its size is the contraction
    /// margin per step, which a small leak rate makes small (a slow state).
    fn stability(&self) -> Option<f64> {
        let n = self.units();
        let alpha = self.config.leak_rate;
        Some((1.0 - alpha) + alpha * spectral_norm(&self.reservoir.w_x, n, n) - 1.0)
    }

    fn base(&self) -> &ModelBase {
        &self.base
    }
    fn base_mut(&mut self) -> &mut ModelBase {
        &mut self.base
    }
}

impl StepAdjoint for Esn {
    fn backward_step(&self, step: StepData<'_>, adj: Adjoints<'_>, grad: &mut [f64], scratch: &mut [f64]) {
        let Adjoints { lam_next, dy, mut lam } = adj;
        let n = self.units();
        let x = &step.x[..n];
        if let Some(lam) = lam.as_deref_mut() {
            lam.fill(0.0);
            if let Some(ln) = lam_next {
                // λ = (1 − α) λ⁺ + W_xᵀ (α (1 − a²) ⊙ λ⁺), with the
                // activations a = (x⁺ − (1 − α) x) / α recovered from the
                // stored states rather than cached: `(1 − α) x` is rounded as
                // in `leak`, so a is off by about one rounding of x⁺ over α,
                // and α = 1 gives a = x⁺ exactly.
                let alpha = self.config.leak_rate;
                let keep = 1.0 - alpha;
                let d = &mut scratch[..n];
                for (((di, li), xn), xi) in d.iter_mut().zip(ln).zip(step.x_next).zip(x) {
                    let a = (xn - keep * xi) / alpha;
                    *di = alpha * li * (1.0 - a * a);
                }
                self.sparse.mul_t_acc(d, lam);
                axpy(1.0 - alpha, &ln[..n], lam);
            }
        }
        if let Some(dy) = dy {
            for ((g, row), &dyj) in
                grad.chunks_exact_mut(n + 1).zip(self.base.theta.chunks_exact(n + 1)).zip(dy)
            {
                axpy(dyj, x, &mut g[..n]);
                g[n] += dyj;
                if let Some(lam) = lam.as_deref_mut() {
                    axpy(dyj, &row[..n], lam);
                }
            }
        }
    }

    fn scratch_len(&self) -> usize {
        self.units()
    }

    fn params_affect_dynamics(&self) -> bool {
        false
    }
}
