//! Output-injection observers for any family: the extended Kalman filter, and a constant gain
//! from the steady-state Riccati equation of one linearisation.
//!
//! Both treat the model as x⁺ = f(x, u) + w, y = g(x) + v with w ~ N(0, q I), v ~ N(0, r I) in
//! normalised units; q stands for the model's error (mismatch, drift), r for the measurement
//! noise, and only their ratio shapes the gain. Linearisations come from
//! [`RecurrentModel::state_jacobians`].
//!
//! Cost per sample: the EKF does two Jacobian evaluations and a few n_x x n_x products, O(n_x³)
//! (a few microseconds at n_x = 20, about a millisecond at n_x = 100, tens of milliseconds at
//! 300); the steady-state form is one model step plus an n_x x n_y product, and pays its
//! O(n_x³) per Riccati iteration once, at design time. [`KalmanMode::Auto`](super::KalmanMode)
//! picks between them by state size.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{all_finite, ObserverError, StateEstimator};
use crate::models::RecurrentModel;

/// Noise levels of the Kalman estimators (variances in normalised units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct KalmanSettings {
    /// q: variance per state of the process noise, Q = q I.
    pub process_noise: f64,
    /// r: variance per output of the measurement noise, R = r I.
    pub measurement_noise: f64,
    /// p₀: initial covariance P₀ = p₀ I (after a reset the state is only known to lie in the
    /// model's operating range).
    pub initial_covariance: f64,
    /// γ: innovations e with d² = eᵀ S⁻¹ e > γ (S the innovation covariance) are scaled down to
    /// d² = γ before they correct the state, so an outlier moves the estimate no further than a
    /// √γ-sigma innovation would (the default 16 is 4 sigma).
    pub innovation_gate: f64,
}

impl Default for KalmanSettings {
    fn default() -> Self {
        Self { process_noise: 1e-3, measurement_noise: 1e-2, initial_covariance: 0.1, innovation_gate: 16.0 }
    }
}

impl KalmanSettings {
    pub(super) fn validate(&self) -> Result<(), ObserverError> {
        let values = [
            ("process_noise", self.process_noise),
            ("measurement_noise", self.measurement_noise),
            ("initial_covariance", self.initial_covariance),
            ("innovation_gate", self.innovation_gate),
        ];
        for (name, v) in values {
            if !(v.is_finite() && v > 0.0) {
                return Err(ObserverError::InvalidSettings(format!(
                    "{name} must be finite and > 0, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// The state reached from the model's initial state after `steps` samples of the constant
/// input `u`: the operating point of a steady-state design.
pub fn settle(model: &dyn RecurrentModel, u: &[f64], steps: usize) -> Vec<f64> {
    let mut x = model.initial_state();
    let mut next = vec![0.0; x.len()];
    for _ in 0..steps {
        model.step(&x, u, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    x
}

fn symmetrise(p: &mut DMatrix<f64>) {
    let n = p.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
}

fn add_diagonal(p: &mut DMatrix<f64>, v: f64) {
    for i in 0..p.nrows().min(p.ncols()) {
        p[(i, i)] += v;
    }
}

/// The filter gain `P Cᵀ S⁻¹` for symmetric `P` and the factor of the innovation covariance
/// `S = C P Cᵀ + r I` (`None` if `S` is not positive definite).
fn filter_gain(p: &DMatrix<f64>, c: &DMatrix<f64>, r: f64) -> Option<(DMatrix<f64>, Cholesky<f64, Dyn>)> {
    let pct = p * c.transpose();
    let mut s = c * &pct;
    add_diagonal(&mut s, r);
    let chol = s.cholesky()?;
    let k = chol.solve(&pct.transpose()).transpose();
    Some((k, chol))
}

/// The innovation `y − ŷ`, scaled down to `eᵀ S⁻¹ e = gate` if it is larger.
fn gated_innovation(y: &[f64], y_hat: &[f64], s: &Cholesky<f64, Dyn>, gate: f64) -> DVector<f64> {
    let e = DVector::from_iterator(y_hat.len(), y.iter().zip(y_hat).map(|(a, b)| a - b));
    let d2 = e.dot(&s.solve(&e));
    if d2 > gate {
        e * (gate / d2).sqrt()
    } else {
        e
    }
}

/// Extended Kalman filter: per sample, a measurement update with the Jacobian at the prior
/// estimate, x̂_{k|k} = x̂_k + K_k (y_k − g(x̂_k)), K_k = P Cᵀ (C P Cᵀ + R)⁻¹ (Joseph form for
/// P; the innovation gated by [`KalmanSettings::innovation_gate`]), then the prediction x̂_{k+1} = f(x̂_{k|k}, u_k), P⁺ = A P Aᵀ + Q with A at x̂_{k|k}.
///
/// If a step fails numerically (a non-finite value, an innovation covariance that is not
/// positive definite), that sample falls back to the open-loop prediction and P restarts at
/// P₀; [`fallbacks`](Self::fallbacks) counts such samples.
#[derive(Debug, Clone)]
pub struct Ekf {
    settings: KalmanSettings,
    state: Vec<f64>,
    covariance: DMatrix<f64>,
    next: Vec<f64>,
    y_hat: Vec<f64>,
    fallbacks: u64,
}

impl Ekf {
    /// A filter at the model's initial state with covariance P₀.
    ///
    /// # Errors
    /// [`ObserverError::InvalidSettings`] for non-positive or non-finite noise levels.
    pub fn new(model: &dyn RecurrentModel, settings: &KalmanSettings) -> Result<Self, ObserverError> {
        settings.validate()?;
        let mut ekf = Self {
            settings: settings.clone(),
            state: Vec::new(),
            covariance: DMatrix::zeros(0, 0),
            next: Vec::new(),
            y_hat: Vec::new(),
            fallbacks: 0,
        };
        ekf.reset(model);
        Ok(ekf)
    }

    /// The error covariance P of the current estimate.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.covariance
    }

    /// Samples that fell back to the open-loop prediction.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }

    fn initial_covariance(&self, n: usize) -> DMatrix<f64> {
        DMatrix::identity(n, n) * self.settings.initial_covariance
    }

    /// One filter step into `self.next` and the returned covariance.
    fn try_update(&mut self, model: &dyn RecurrentModel, u: &[f64], y: &[f64]) -> Option<DMatrix<f64>> {
        let ny = model.n_outputs();
        let mut filtered = self.state.clone();
        let mut p = self.covariance.clone();
        if all_finite(&y[..ny]) {
            let c = model.state_jacobians(&self.state, u).ok()?.c;
            let (k, s) = filter_gain(&p, &c, self.settings.measurement_noise)?;
            model.output(&self.state, u, &mut self.y_hat);
            let innovation = gated_innovation(&y[..ny], &self.y_hat, &s, self.settings.innovation_gate);
            for (x, dx) in filtered.iter_mut().zip((&k * innovation).iter()) {
                *x += dx;
            }
            let n = self.state.len();
            let i_kc = DMatrix::identity(n, n) - &k * &c;
            p = &i_kc * &p * i_kc.transpose() + (&k * k.transpose()) * self.settings.measurement_noise;
        }
        let a = model.state_jacobians(&filtered, u).ok()?.a;
        model.step(&filtered, u, &mut self.next);
        let mut p_next = &a * p * a.transpose();
        add_diagonal(&mut p_next, self.settings.process_noise);
        symmetrise(&mut p_next);
        (all_finite(&self.next) && all_finite(p_next.as_slice())).then_some(p_next)
    }
}

impl StateEstimator for Ekf {
    fn name(&self) -> &'static str {
        "ekf"
    }

    fn reset(&mut self, model: &dyn RecurrentModel) {
        self.state = model.initial_state();
        let n = self.state.len();
        self.covariance = self.initial_covariance(n);
        self.next = vec![0.0; n];
        self.y_hat = vec![0.0; model.n_outputs()];
    }

    fn update(&mut self, model: &dyn RecurrentModel, u: &[f64], y_measured: &[f64]) {
        match self.try_update(model, u, y_measured) {
            Some(p) => self.covariance = p,
            None => {
                self.fallbacks += 1;
                model.step(&self.state, u, &mut self.next);
                self.covariance = self.initial_covariance(self.state.len());
            }
        }
        std::mem::swap(&mut self.state, &mut self.next);
    }

    fn state(&self) -> &[f64] {
        &self.state
    }

    fn set_state(&mut self, x: &[f64]) {
        self.state.copy_from_slice(x);
    }
}

/// Most Riccati iterations of a steady-state design.
const RICCATI_MAX_ITERATIONS: usize = 20_000;
/// Relative change of P (Frobenius) below which the Riccati iteration has settled.
const RICCATI_TOLERANCE: f64 = 1e-10;
/// Samples of constant input that define the operating point.
const SETTLE_STEPS: usize = 500;

/// Constant-gain output injection x̂⁺ = f(x̂, u) + K (y − g(x̂)) (innovation gated as in the
/// EKF, with the steady-state innovation covariance), with K the steady-state
/// one-step-predictor Kalman gain K = A P Cᵀ (C P Cᵀ + R)⁻¹ of the linearisation (A, C) at the
/// operating point the model settles to under a constant input (zero by default), where P
/// solves P = A P Aᵀ − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ + Q (iterated from P₀ to convergence).
///
/// The gain is exact for the linearisation only; far from the operating point it is a
/// heuristic. After a weight update it is redesigned at the same operating input.
#[derive(Debug, Clone)]
pub struct SteadyStateKalman {
    settings: KalmanSettings,
    operating_input: Vec<f64>,
    design: SteadyStateDesign,
    state: Vec<f64>,
    next: Vec<f64>,
    y_hat: Vec<f64>,
}

impl SteadyStateKalman {
    /// Designs the gain at the operating point of `operating_input` and starts at the model's
    /// initial state.
    ///
    /// # Errors
    /// [`ObserverError`] for invalid settings, an input of the wrong length, or a Riccati
    /// iteration that does not converge (outputs that do not detect an unstable mode).
    pub fn design(
        model: &dyn RecurrentModel,
        settings: &KalmanSettings,
        operating_input: &[f64],
    ) -> Result<Self, ObserverError> {
        settings.validate()?;
        if operating_input.len() != model.n_inputs() || !all_finite(operating_input) {
            return Err(ObserverError::InvalidSettings(format!(
                "operating input must hold {} finite values",
                model.n_inputs()
            )));
        }
        let design = steady_state_gain(model, settings, operating_input)?;
        let mut estimator = Self {
            settings: settings.clone(),
            operating_input: operating_input.to_vec(),
            design,
            state: Vec::new(),
            next: Vec::new(),
            y_hat: Vec::new(),
        };
        estimator.reset(model);
        Ok(estimator)
    }

    /// The gain K, `n_states x n_outputs`.
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.design.gain
    }

    /// Riccati iterations the last design took.
    pub fn iterations(&self) -> usize {
        self.design.iterations
    }
}

/// The operating point of a steady-state design: the state the model settles to under the
/// constant input `u`.
pub(super) fn operating_point(model: &dyn RecurrentModel, u: &[f64]) -> Vec<f64> {
    settle(model, u, SETTLE_STEPS)
}

/// A steady-state design: the predictor gain, the innovation covariance's factor and the
/// number of Riccati iterations.
#[derive(Debug, Clone)]
pub(super) struct SteadyStateDesign {
    pub gain: DMatrix<f64>,
    pub innovation: Cholesky<f64, Dyn>,
    pub iterations: usize,
}

/// The steady-state design at the operating point of `u`.
fn steady_state_gain(
    model: &dyn RecurrentModel,
    settings: &KalmanSettings,
    u: &[f64],
) -> Result<SteadyStateDesign, ObserverError> {
    predictor_gain(model, settings, &operating_point(model, u), u)
}

/// The steady-state design of the linearisation at `(x, u)`.
pub(super) fn predictor_gain(
    model: &dyn RecurrentModel,
    settings: &KalmanSettings,
    x: &[f64],
    u: &[f64],
) -> Result<SteadyStateDesign, ObserverError> {
    let jac = model.state_jacobians(x, u)?;
    let (a, c) = (&jac.a, &jac.c);
    let n = x.len();
    let mut p = DMatrix::identity(n, n) * settings.initial_covariance;
    let not_positive = || ObserverError::Design("innovation covariance is not positive definite".into());
    for iteration in 1..=RICCATI_MAX_ITERATIONS {
        let (k, _) = filter_gain(&p, c, settings.measurement_noise).ok_or_else(not_positive)?;
        // Filtered covariance, then the prediction: the same recursion as the EKF's.
        let filtered = &p - &k * c * &p;
        let mut p_next = a * filtered * a.transpose();
        add_diagonal(&mut p_next, settings.process_noise);
        symmetrise(&mut p_next);
        if !all_finite(p_next.as_slice()) {
            return Err(ObserverError::Design("Riccati iteration diverged".into()));
        }
        let change = (&p_next - &p).norm();
        let scale = p_next.norm();
        p = p_next;
        if change <= RICCATI_TOLERANCE * scale {
            let (k, innovation) = filter_gain(&p, c, settings.measurement_noise).ok_or_else(not_positive)?;
            return Ok(SteadyStateDesign { gain: a * k, innovation, iterations: iteration });
        }
    }
    Err(ObserverError::Design(format!("Riccati iteration did not settle in {RICCATI_MAX_ITERATIONS} steps")))
}

impl StateEstimator for SteadyStateKalman {
    fn name(&self) -> &'static str {
        "steady_kalman"
    }

    fn reset(&mut self, model: &dyn RecurrentModel) {
        self.state = model.initial_state();
        self.next = vec![0.0; self.state.len()];
        self.y_hat = vec![0.0; model.n_outputs()];
    }

    fn update(&mut self, model: &dyn RecurrentModel, u: &[f64], y_measured: &[f64]) {
        model.step(&self.state, u, &mut self.next);
        let ny = self.y_hat.len();
        let gain = &self.design.gain;
        let fits = gain.nrows() == self.state.len() && gain.ncols() == ny;
        if fits && all_finite(&y_measured[..ny]) {
            model.output(&self.state, u, &mut self.y_hat);
            let e = gated_innovation(
                &y_measured[..ny],
                &self.y_hat,
                &self.design.innovation,
                self.settings.innovation_gate,
            );
            for (i, x) in self.next.iter_mut().enumerate() {
                *x += (0..ny).map(|j| gain[(i, j)] * e[j]).sum::<f64>();
            }
        }
        std::mem::swap(&mut self.state, &mut self.next);
    }

    fn state(&self) -> &[f64] {
        &self.state
    }

    fn set_state(&mut self, x: &[f64]) {
        self.state.copy_from_slice(x);
    }

    fn weights_changed(&mut self, model: &dyn RecurrentModel) {
        if let Ok(design) = steady_state_gain(model, &self.settings, &self.operating_input) {
            self.design = design;
        }
    }
}
