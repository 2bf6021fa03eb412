//! Gains of the LSTM gate observer: the convergence bound of Terzi et al. 2021, a cheap
//! numerical design that minimises it, and a Kalman-matched alternative.
//!
//! # The bound
//! With the output error e = y − ŷ = U_y (h − ĥ) injected into gate g ∈ {f, i, o}, the gate's
//! pre-activation error is (U_g − L_g U_y)(h − ĥ), so the δISS argument for the model goes
//! through with U_g replaced by U_g − L_g U_y. Writing the state errors as e_c = c − ĉ and
//! e_h = h − ĥ and splitting f∘c − f̂∘ĉ = f̂∘e_c + (f − f̂)∘c (and likewise for the other
//! products), ‖e_c⁺‖₂ ≤ σ̄ᵒ_f ‖e_c‖₂ + α ‖e_h‖₂ and ‖e_h⁺‖₂ ≤ σ̄ᵒ_o ‖e_c⁺‖₂ + ¼ φ̄ ‖U_o − L_o U_y‖₂
//! ‖e_h‖₂, that is the error is bounded by the iterates of
//!
//! A_o = [[σ̄ᵒ_f, α], [σ̄ᵒ_o σ̄ᵒ_f, σ̄ᵒ_o α + ¼ φ̄ ‖U_o − L_o U_y‖₂]],
//! α = ¼ ‖U_f − L_f U_y‖₂ c̄ + σ̄ᵒ_i ‖U_c‖₂ + ¼ ‖U_i − L_i U_y‖₂ φ̄_c,
//!
//! where c̄ = σ̄_i φ̄_c / (1 − σ̄_f) bounds the plant's cell state, φ̄ = tanh(c̄), and the observer's
//! gate bounds are recomputed from its pre-activation W_g u + (U_g − L_g U_y) ĥ + L_g U_y h + b_g:
//! σ̄ᵒ_g = σ(‖[W_g, U_g − L_g U_y, L_g U_y, b_g]‖∞). The plant's bounds (σ̄_f, σ̄_i, φ̄_c, without
//! ᵒ) are those of the model. With L = 0, A_o is the model's own δISS matrix A_δ, so
//! `ρ(A_o(0))` is the model's certificate (negative [`RecurrentModel::stability_residual`] ⇔
//! `ρ < 1`), and the bound design, which has L = 0 among its candidates, can only improve on
//! it.
//!
//! **The convergence guarantee needs ρ(A_o) < 1** (and, as every gate bound here, inputs in
//! [-1, 1], a plant that is the model, y = U_y h + b_y, and a plant cell state inside its
//! invariant set |c| ≤ c̄, which it enters after a transient). For a trained model the minimised
//! bound often stays ≥ 1; the observer is then a heuristic estimator, still well defined and
//! bounded (every gate is a sigmoid), and [`ObserverBound::holds`] says so.
//!
//! # The designs
//! [`LstmGainMethod::MinimiseBound`], the paper's, gradient-free and cheap (one bound evaluation
//! is three h x h singular value decompositions, about 2000 of them take a few tens of
//! milliseconds at h = 10):
//! 1. the least-squares gains D_g = U_g U_y⁺, which cancel as much of U_g as the range of U_yᵀ
//!    allows (minimum ‖U_g − L_g U_y‖_F), are scanned along κ D for κ ∈ [0, 1] and the best
//!    point (possibly κ = 0, no injection) is kept;
//! 2. a (1+1) evolution strategy with the 1/5 success rule refines all 3·h·n_y gains for a fixed
//!    number of bound evaluations, from a seeded generator, so a design is reproducible.
//!
//! The bound is loose for trained models: the shipped LSTM has ρ(A_δ) in the thousands, because
//! its forget gates can saturate (σ̄_f → 1 makes c̄ large). The minimised bound then stays far
//! above 1 and says little about the observer's actual error, so
//! [`LstmGainMethod::MatchKalman`] offers a design by performance instead: the gains L_g whose
//! first-order injection Σ_g (∂x⁺/∂a_g) L_g (a_g the pre-activation of gate g) best reproduces
//! the steady-state Kalman predictor gain K of the linearisation at the operating point of zero
//! input, in least squares over that point and 199 states the model then visits under seeded
//! random inputs (a single point can be degenerate: at c = 0 with a zero candidate no gate can
//! move the state). ∂x⁺/∂a_g is diagonal per unit, so this is a 3-unknown ridge least-squares
//! problem per unit and output. Its bound is reported the same way and carries the same caveat
//! (for the shipped LSTM these gains raise it, from about 3300 to about 3900, while they cut
//! the tracking error; see `compare`).
//!
//! After a weight update the bound design restarts from the previous gains as well as from
//! its usual candidates, with a smaller budget; the Kalman-matched design is simply redone.

use nalgebra::{DMatrix, Matrix2x3, Matrix3, Vector2};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::error::ObserverError;
use super::kalman::{operating_point, predictor_gain, KalmanSettings};
use crate::models::{Family, Lstm, LstmConfig, RecurrentModel};
use crate::rng::Rng;

/// Forget gate, in the parameter layout's order `f, i, o, c`.
pub(super) const F: usize = 0;
/// Input gate.
pub(super) const I: usize = 1;
/// Output gate.
pub(super) const O: usize = 2;
/// Candidate.
pub(super) const C: usize = 3;

pub(super) fn sigmoid(a: f64) -> f64 {
    1.0 / (1.0 + (-a).exp())
}

/// An LSTM's weights read from its parameter vector in the layout documented in
/// `models::lstm` (gates `f, i, o, c`, each `W`, `U`, `b`; then `U_y`, `b_y`), so the observer
/// works from any [`RecurrentModel`] of the LSTM family.
#[derive(Debug, Clone, Copy)]
pub(super) struct LstmView<'a> {
    theta: &'a [f64],
    /// Inputs.
    pub nu: usize,
    /// Units.
    pub nh: usize,
    /// Outputs.
    pub ny: usize,
}

impl<'a> LstmView<'a> {
    pub fn of(model: &'a dyn RecurrentModel, estimator: &'static str) -> Result<Self, ObserverError> {
        if model.family() != Family::Lstm {
            return Err(ObserverError::WrongFamily { estimator, family: model.family() });
        }
        let (nu, nh, ny) = (model.n_inputs(), model.n_states() / 2, model.n_outputs());
        let theta = model.params();
        let expected = Lstm::param_count(&LstmConfig { hidden: nh }, nu, ny);
        if theta.len() != expected || model.n_states() != 2 * nh {
            return Err(ObserverError::InvalidSettings(format!(
                "lstm parameter vector of length {} does not fit {nh} units, {nu} inputs and {ny} outputs",
                theta.len()
            )));
        }
        Ok(Self { theta, nu, nh, ny })
    }

    fn gate_len(&self) -> usize {
        self.nh * (self.nu + self.nh + 1)
    }
    /// `W_g`, `nh x nu` row-major.
    pub fn w(&self, g: usize) -> &'a [f64] {
        let s = g * self.gate_len();
        &self.theta[s..s + self.nh * self.nu]
    }
    /// `U_g`, `nh x nh` row-major.
    pub fn u(&self, g: usize) -> &'a [f64] {
        let s = g * self.gate_len() + self.nh * self.nu;
        &self.theta[s..s + self.nh * self.nh]
    }
    /// `b_g`.
    pub fn b(&self, g: usize) -> &'a [f64] {
        let s = g * self.gate_len() + self.nh * (self.nu + self.nh);
        &self.theta[s..s + self.nh]
    }
    /// `U_y`, `ny x nh` row-major.
    pub fn uy(&self) -> &'a [f64] {
        let s = 4 * self.gate_len();
        &self.theta[s..s + self.ny * self.nh]
    }
    /// `b_y`.
    pub fn by(&self) -> &'a [f64] {
        let s = 4 * self.gate_len() + self.ny * self.nh;
        &self.theta[s..s + self.ny]
    }
}

/// Gains L_f, L_i, L_o of the gate observer, each `hidden x n_outputs`, row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LstmGains {
    /// Units h.
    pub hidden: usize,
    /// Outputs n_y.
    pub n_outputs: usize,
    /// Forget-gate gain L_f.
    pub l_f: Vec<f64>,
    /// Input-gate gain L_i.
    pub l_i: Vec<f64>,
    /// Output-gate gain L_o.
    pub l_o: Vec<f64>,
}

impl LstmGains {
    /// No injection: the observer is then the open-loop model.
    pub fn zeros(hidden: usize, n_outputs: usize) -> Self {
        let z = vec![0.0; hidden * n_outputs];
        Self { hidden, n_outputs, l_f: z.clone(), l_i: z.clone(), l_o: z }
    }

    /// The gain of gate `g` (`F`, `I` or `O`).
    pub(super) fn gate(&self, g: usize) -> &[f64] {
        match g {
            F => &self.l_f,
            I => &self.l_i,
            _ => &self.l_o,
        }
    }

    /// `true` if the sizes fit the model (the per-sample check).
    pub(super) fn fits(&self, view: &LstmView<'_>) -> bool {
        let len = view.nh * view.ny;
        self.hidden == view.nh
            && self.n_outputs == view.ny
            && [&self.l_f, &self.l_i, &self.l_o].iter().all(|l| l.len() == len)
    }

    pub(super) fn check(&self, view: &LstmView<'_>) -> Result<(), ObserverError> {
        if !self.fits(view) {
            return Err(ObserverError::InvalidSettings(format!(
                "gains for {} units and {} outputs do not fit a model with {} and {}",
                self.hidden, self.n_outputs, view.nh, view.ny
            )));
        }
        if !super::all_finite(&self.flat()) {
            return Err(ObserverError::InvalidSettings("gains must be finite".into()));
        }
        Ok(())
    }

    fn flat(&self) -> Vec<f64> {
        [&self.l_f[..], &self.l_i, &self.l_o].concat()
    }

    fn from_flat(hidden: usize, n_outputs: usize, v: &[f64]) -> Self {
        let m = hidden * n_outputs;
        Self {
            hidden,
            n_outputs,
            l_f: v[..m].to_vec(),
            l_i: v[m..2 * m].to_vec(),
            l_o: v[2 * m..3 * m].to_vec(),
        }
    }
}

/// The observer's convergence bound for one model and one set of gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObserverBound {
    /// ρ(A_o): the estimation error contracts if below 1.
    pub rho: f64,
    /// ρ(A_δ) of the model alone, the same bound with zero gains.
    pub model_rho: f64,
    /// Observer gate bounds σ̄ᵒ_f, σ̄ᵒ_i, σ̄ᵒ_o.
    pub gate_bounds: [f64; 3],
    /// ‖U_g − L_g U_y‖₂ for g = f, i, o.
    pub recurrent_norms: [f64; 3],
}

impl ObserverBound {
    /// `true` if the bound certifies convergence (ρ < 1).
    pub fn holds(&self) -> bool {
        self.rho < 1.0
    }
}

/// The parts of the bound that do not depend on the gains.
struct BoundData {
    nh: usize,
    ny: usize,
    /// `U_g` as matrices, g = f, i, o.
    u: [DMatrix<f64>; 3],
    /// `U_y`.
    uy: DMatrix<f64>,
    /// Row sums of |W_g| + |b_g|, g = f, i, o.
    fixed_rows: [Vec<f64>; 3],
    /// Plant cell-state bound c̄, φ̄ = tanh(c̄), φ̄_c, ‖U_c‖₂.
    c_bar: f64,
    phi: f64,
    phi_c: f64,
    norm_uc: f64,
}

pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn spectral_norm(m: &DMatrix<f64>) -> f64 {
    m.singular_values().iter().fold(0.0, |a: f64, &s| a.max(s))
}

/// ‖[W U b]‖∞ of one gate.
fn gate_row_bound(view: &LstmView<'_>, g: usize) -> f64 {
    let (nu, nh) = (view.nu, view.nh);
    (0..nh)
        .map(|r| {
            let w: f64 = view.w(g)[r * nu..(r + 1) * nu].iter().map(|v| v.abs()).sum();
            let u: f64 = view.u(g)[r * nh..(r + 1) * nh].iter().map(|v| v.abs()).sum();
            w + u + view.b(g)[r].abs()
        })
        .fold(0.0, f64::max)
}

impl BoundData {
    fn new(view: &LstmView<'_>) -> Self {
        let (nu, nh, ny) = (view.nu, view.nh, view.ny);
        let mat = |g: usize| DMatrix::from_row_slice(nh, nh, view.u(g));
        let rows = |g: usize| {
            (0..nh)
                .map(|r| {
                    view.w(g)[r * nu..(r + 1) * nu].iter().map(|v| v.abs()).sum::<f64>() + view.b(g)[r].abs()
                })
                .collect::<Vec<f64>>()
        };
        let sf = sigmoid(gate_row_bound(view, F));
        let si = sigmoid(gate_row_bound(view, I));
        let phi_c = gate_row_bound(view, C).tanh();
        let c_bar = si * phi_c / (1.0 - sf);
        Self {
            nh,
            ny,
            u: [mat(F), mat(I), mat(O)],
            uy: DMatrix::from_row_slice(ny, nh, view.uy()),
            fixed_rows: [rows(F), rows(I), rows(O)],
            c_bar,
            phi: c_bar.tanh(),
            phi_c,
            norm_uc: spectral_norm(&DMatrix::from_row_slice(nh, nh, view.u(C))),
        }
    }

    /// The bound for gains stacked as `[L_f; L_i; L_o]` (each `nh x ny` row-major).
    fn evaluate(&self, flat: &[f64]) -> ObserverBound {
        let m = self.nh * self.ny;
        let mut gate_bounds = [0.0; 3];
        let mut recurrent_norms = [0.0; 3];
        for g in 0..3 {
            let l = DMatrix::from_row_slice(self.nh, self.ny, &flat[g * m..(g + 1) * m]);
            let lu = &l * &self.uy;
            let diff = &self.u[g] - &lu;
            recurrent_norms[g] = spectral_norm(&diff);
            let row_bound = (0..self.nh)
                .map(|r| {
                    self.fixed_rows[g][r]
                        + diff.row(r).iter().map(|v| v.abs()).sum::<f64>()
                        + lu.row(r).iter().map(|v| v.abs()).sum::<f64>()
                })
                .fold(0.0, f64::max);
            gate_bounds[g] = sigmoid(row_bound);
        }
        let a = self.matrix(gate_bounds, recurrent_norms);
        ObserverBound { rho: spectral_radius(a), model_rho: f64::NAN, gate_bounds, recurrent_norms }
    }

    /// A_o from the gate bounds and the recurrent norms.
    fn matrix(&self, gate_bounds: [f64; 3], norms: [f64; 3]) -> [[f64; 2]; 2] {
        let [sf, si, so] = gate_bounds;
        let alpha = 0.25 * norms[0] * self.c_bar + si * self.norm_uc + 0.25 * norms[1] * self.phi_c;
        [[sf, alpha], [so * sf, so * alpha + 0.25 * self.phi * norms[2]]]
    }
}

/// Spectral radius of a 2 x 2 matrix with non-negative entries (real eigenvalues).
fn spectral_radius(a: [[f64; 2]; 2]) -> f64 {
    let half_trace = 0.5 * (a[0][0] + a[1][1]);
    let disc = 0.25 * (a[0][0] - a[1][1]).powi(2) + a[0][1] * a[1][0];
    half_trace + disc.max(0.0).sqrt()
}

/// The convergence bound of the gate observer with `gains` on `model`.
///
/// # Errors
/// [`ObserverError`] if the model is not an LSTM or the gains do not fit it.
pub fn observer_bound(model: &dyn RecurrentModel, gains: &LstmGains) -> Result<ObserverBound, ObserverError> {
    let view = LstmView::of(model, "lstm_gates")?;
    gains.check(&view)?;
    let data = BoundData::new(&view);
    let zero = vec![0.0; 3 * view.nh * view.ny];
    Ok(ObserverBound { model_rho: data.evaluate(&zero).rho, ..data.evaluate(&gains.flat()) })
}

/// `det(I − A_δ)` of the model alone; the model's δISS residual is its negative.
#[cfg(test)]
pub(super) fn model_det_i_minus_a(model: &dyn RecurrentModel) -> f64 {
    let view = LstmView::of(model, "lstm_gates").expect("an lstm");
    let data = BoundData::new(&view);
    let b = data.evaluate(&vec![0.0; 3 * view.nh * view.ny]);
    let a = data.matrix(b.gate_bounds, b.recurrent_norms);
    (1.0 - a[0][0]) * (1.0 - a[1][1]) - a[0][1] * a[1][0]
}

/// Which objective the gate gains are designed for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LstmGainMethod {
    /// Minimise the convergence bound ρ(A_o) (the paper's design; see the module documentation).
    MinimiseBound,
    /// Match the steady-state Kalman predictor gain K of the operating point of zero input to
    /// first order: the gate gains whose linearised injection Σ_g (∂x⁺/∂a_g) L_g is closest to
    /// K over states the model visits (least squares with a ridge, solved per unit).
    MatchKalman,
}

/// States at which the Kalman-matched design fits the injection.
const MATCH_POINTS: usize = 200;
/// Samples each random input level of the Kalman-matched design is held.
const MATCH_HOLD: usize = 20;

/// ∂(c⁺_i, h⁺_i) / ∂(a_f,i, a_i,i, a_o,i): how unit i's next state responds to its three gate
/// pre-activations at `(x, u)`.
pub(super) fn gate_sensitivities(view: &LstmView<'_>, x: &[f64], u: &[f64], i: usize) -> Matrix2x3<f64> {
    let (nu, nh) = (view.nu, view.nh);
    let (c, h) = x[..2 * nh].split_at(nh);
    let pre = |g: usize| {
        view.b(g)[i] + dot(&view.w(g)[i * nu..(i + 1) * nu], u) + dot(&view.u(g)[i * nh..(i + 1) * nh], h)
    };
    let (f, ig, o) = (sigmoid(pre(F)), sigmoid(pre(I)), sigmoid(pre(O)));
    let candidate = pre(C).tanh();
    let tc = (f * c[i] + ig * candidate).tanh();
    let kf = c[i] * f * (1.0 - f);
    let ki = candidate * ig * (1.0 - ig);
    let ko = tc * o * (1.0 - o);
    let dh_dc = o * (1.0 - tc * tc);
    Matrix2x3::new(kf, ki, 0.0, dh_dc * kf, dh_dc * ki, ko)
}

/// How the gate observer's gains are designed; see the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct LstmGainDesign {
    /// The objective.
    pub method: LstmGainMethod,
    /// `minimise_bound`: points κ = j / n, j = 0 … n, of the scan along the least-squares gains.
    pub line_points: usize,
    /// `minimise_bound`: bound evaluations of the random-search refinement (0 skips it).
    pub evaluations: usize,
    /// `minimise_bound`: evaluations when redesigning after a weight update, starting from the
    /// old gains.
    pub redesign_evaluations: usize,
    /// `minimise_bound`: seed of the refinement's random steps.
    pub seed: u64,
    /// `match_kalman`: noise levels of the Kalman gain that is matched.
    pub noise: KalmanSettings,
    /// `match_kalman`: ridge λ of the per-unit least squares; keeps the gains finite where the
    /// gates are saturated and their derivatives vanish.
    pub ridge: f64,
}

impl Default for LstmGainDesign {
    fn default() -> Self {
        Self {
            method: LstmGainMethod::MinimiseBound,
            line_points: 20,
            evaluations: 2000,
            redesign_evaluations: 300,
            seed: 1,
            noise: KalmanSettings::default(),
            ridge: 1e-3,
        }
    }
}

impl LstmGainDesign {
    /// The Kalman-matched design with default settings.
    pub fn match_kalman() -> Self {
        Self { method: LstmGainMethod::MatchKalman, ..Self::default() }
    }

    /// Designs gains for `model`. The bound minimisation also tries `previous` gains as a start
    /// and refines for `evaluations` steps.
    ///
    /// # Errors
    /// [`ObserverError`] if the model is not an LSTM, `previous` does not fit it, or the
    /// Kalman gain cannot be designed.
    pub(super) fn design(
        &self,
        model: &dyn RecurrentModel,
        previous: Option<&LstmGains>,
        evaluations: usize,
    ) -> Result<(LstmGains, ObserverBound), ObserverError> {
        match self.method {
            LstmGainMethod::MinimiseBound => self.minimise_bound(model, previous, evaluations),
            LstmGainMethod::MatchKalman => self.match_kalman_gain(model),
        }
    }

    fn match_kalman_gain(
        &self,
        model: &dyn RecurrentModel,
    ) -> Result<(LstmGains, ObserverBound), ObserverError> {
        let view = LstmView::of(model, "lstm_gates")?;
        let (nu, nh, ny) = (view.nu, view.nh, view.ny);
        let u0 = vec![0.0; nu];
        let x0 = operating_point(model, &u0);
        let k = predictor_gain(model, &self.noise, &x0, &u0)?.gain;
        // Points where the injection is matched: the operating point, then the states visited
        // under random piecewise-constant inputs from it (the gates' derivatives vanish at some
        // single points, e.g. everywhere at c = 0 for a network without biases).
        let mut rng = Rng::new(self.seed);
        let (mut x, mut u) = (x0, u0);
        let mut next = vec![0.0; 2 * nh];
        let mut normal = vec![Matrix3::<f64>::zeros(); nh];
        let mut rhs = vec![nalgebra::Matrix3xX::<f64>::zeros(ny); nh];
        for t in 0..MATCH_POINTS {
            for i in 0..nh {
                let m = gate_sensitivities(&view, &x, &u, i);
                normal[i] += m.transpose() * m;
                for j in 0..ny {
                    let target = Vector2::new(k[(i, j)], k[(nh + i, j)]);
                    let mut column = rhs[i].column_mut(j);
                    column += m.transpose() * target;
                }
            }
            if t % MATCH_HOLD == 0 {
                u.iter_mut().for_each(|v| *v = rng.uniform_in(-1.0, 1.0));
            }
            model.step(&x, &u, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        let mut gains = LstmGains::zeros(nh, ny);
        for i in 0..nh {
            let regularised = normal[i] + Matrix3::identity() * (self.ridge * MATCH_POINTS as f64);
            let Some(inverse) = regularised.try_inverse() else { continue };
            let l = inverse * &rhs[i];
            for j in 0..ny {
                gains.l_f[i * ny + j] = l[(0, j)];
                gains.l_i[i * ny + j] = l[(1, j)];
                gains.l_o[i * ny + j] = l[(2, j)];
            }
        }
        let bound = observer_bound(model, &gains)?;
        Ok((gains, bound))
    }

    fn minimise_bound(
        &self,
        model: &dyn RecurrentModel,
        previous: Option<&LstmGains>,
        evaluations: usize,
    ) -> Result<(LstmGains, ObserverBound), ObserverError> {
        let view = LstmView::of(model, "lstm_gates")?;
        if let Some(p) = previous {
            p.check(&view)?;
        }
        let (nh, ny) = (view.nh, view.ny);
        let data = BoundData::new(&view);
        let cost = |v: &[f64]| {
            let rho = data.evaluate(v).rho;
            if rho.is_finite() {
                rho
            } else {
                f64::INFINITY
            }
        };
        let zero = vec![0.0; 3 * nh * ny];
        let model_rho = cost(&zero);

        // Least-squares cancellation D_g = U_g U_y⁺, scanned along κ.
        let pinv = data.uy.clone().pseudo_inverse(1e-10).unwrap_or_else(|_| DMatrix::zeros(nh, ny));
        let mut direction = Vec::with_capacity(3 * nh * ny);
        for g in 0..3 {
            let d = &data.u[g] * &pinv;
            // Row-major flattening of the nh x ny matrix.
            for r in 0..nh {
                direction.extend(d.row(r).iter().copied());
            }
        }
        let (mut best, mut best_cost) = (zero.clone(), model_rho);
        let points = self.line_points.max(1);
        for j in 1..=points {
            let kappa = j as f64 / points as f64;
            let candidate: Vec<f64> = direction.iter().map(|d| kappa * d).collect();
            let c = cost(&candidate);
            if c < best_cost {
                (best, best_cost) = (candidate, c);
            }
        }
        if let Some(p) = previous {
            let flat = p.flat();
            let c = cost(&flat);
            if c < best_cost {
                (best, best_cost) = (flat, c);
            }
        }

        // (1+1) evolution strategy with the 1/5 success rule.
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
        let mut sigma = 0.1 * rms(&direction).max(rms(&best)).max(0.01);
        let mut rng = Rng::new(self.seed);
        let mut candidate = best.clone();
        for _ in 0..evaluations {
            for (c, b) in candidate.iter_mut().zip(&best) {
                *c = b + sigma * rng.normal();
            }
            let c = cost(&candidate);
            if c < best_cost {
                best_cost = c;
                best.copy_from_slice(&candidate);
                sigma *= 1.5;
            } else {
                sigma *= 1.5f64.powf(-0.25);
            }
            if sigma < 1e-9 {
                break;
            }
        }
        let gains = LstmGains::from_flat(nh, ny, &best);
        let bound = ObserverBound { model_rho, ..data.evaluate(&best) };
        Ok((gains, bound))
    }

    pub(super) fn validate(&self) -> Result<(), ObserverError> {
        if self.line_points == 0 {
            return Err(ObserverError::InvalidSettings("line_points must be at least 1".into()));
        }
        if !(self.ridge.is_finite() && self.ridge > 0.0) {
            return Err(ObserverError::InvalidSettings(format!(
                "ridge must be finite and > 0, got {}",
                self.ridge
            )));
        }
        self.noise.validate()
    }
}
