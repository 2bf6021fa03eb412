//! The choice of estimator as data, and one type that holds any of them.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::kalman::{Ekf, KalmanSettings, SteadyStateKalman};
use super::lstm_gain::LstmGainDesign;
use super::lstm_gates::LstmGateObserver;
use super::open_loop::OpenLoop;
use super::{ObserverError, StateEstimator};
use crate::models::{Family, RecurrentModel};

/// Per-step EKF or constant gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum KalmanMode {
    /// The EKF up to `max_ekf_states` states, the steady-state gain above.
    Auto,
    /// Always the EKF.
    Extended,
    /// Always the steady-state gain.
    SteadyState,
}

/// Settings of the Kalman estimators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct KalmanConfig {
    /// Noise levels.
    pub noise: KalmanSettings,
    /// Which form.
    pub mode: KalmanMode,
    /// Largest state for which `Auto` runs the EKF (its cost grows as n_x³ per sample).
    pub max_ekf_states: usize,
    /// Constant input whose operating point the steady-state gain linearises at; zeros (the
    /// middle of the normalised range) if absent.
    pub operating_input: Option<Vec<f64>>,
}

impl Default for KalmanConfig {
    fn default() -> Self {
        Self {
            noise: KalmanSettings::default(),
            mode: KalmanMode::Auto,
            max_ekf_states: 64,
            operating_input: None,
        }
    }
}

/// Which estimator to run, e.g. `{"kind": "ekf"}` or `{"kind": "lstm_gates", "evaluations": 500}`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EstimatorConfig {
    /// [`OpenLoop`].
    #[default]
    OpenLoop,
    /// [`LstmGateObserver`] with designed gains (LSTM only).
    LstmGates(LstmGainDesign),
    /// [`Ekf`] or [`SteadyStateKalman`].
    Kalman(KalmanConfig),
}

impl EstimatorConfig {
    /// `true` if the estimator can be built for a model of `family`.
    pub fn applies_to(&self, family: Family) -> bool {
        !matches!(self, Self::LstmGates(_)) || family == Family::Lstm
    }

    /// Builds the estimator for `model`, at its initial state.
    ///
    /// # Errors
    /// [`ObserverError`] for invalid settings, a family the estimator does not apply to, or a
    /// failed gain design.
    pub fn build(&self, model: &dyn RecurrentModel) -> Result<AnyEstimator, ObserverError> {
        Ok(match self {
            Self::OpenLoop => AnyEstimator::OpenLoop(OpenLoop::new(model)),
            Self::LstmGates(design) => AnyEstimator::LstmGates(LstmGateObserver::new(model, design)?),
            Self::Kalman(config) => {
                let extended = match config.mode {
                    KalmanMode::Auto => model.n_states() <= config.max_ekf_states,
                    KalmanMode::Extended => true,
                    KalmanMode::SteadyState => false,
                };
                if extended {
                    AnyEstimator::Ekf(Ekf::new(model, &config.noise)?)
                } else {
                    let zeros = vec![0.0; model.n_inputs()];
                    let u = config.operating_input.as_deref().unwrap_or(&zeros);
                    AnyEstimator::SteadyStateKalman(SteadyStateKalman::design(model, &config.noise, u)?)
                }
            }
        })
    }
}

/// An estimator of any kind; implements [`StateEstimator`] by dispatch.
#[derive(Debug, Clone)]
pub enum AnyEstimator {
    /// Open loop.
    OpenLoop(OpenLoop),
    /// The LSTM gate observer.
    LstmGates(LstmGateObserver),
    /// The extended Kalman filter.
    Ekf(Ekf),
    /// The steady-state Kalman gain.
    SteadyStateKalman(SteadyStateKalman),
}

macro_rules! dispatch {
    ($self:expr, $e:ident => $body:expr) => {
        match $self {
            AnyEstimator::OpenLoop($e) => $body,
            AnyEstimator::LstmGates($e) => $body,
            AnyEstimator::Ekf($e) => $body,
            AnyEstimator::SteadyStateKalman($e) => $body,
        }
    };
}

impl StateEstimator for AnyEstimator {
    fn name(&self) -> &'static str {
        dispatch!(self, e => e.name())
    }
    fn reset(&mut self, model: &dyn RecurrentModel) {
        dispatch!(self, e => e.reset(model))
    }
    fn update(&mut self, model: &dyn RecurrentModel, u: &[f64], y_measured: &[f64]) {
        dispatch!(self, e => e.update(model, u, y_measured))
    }
    fn state(&self) -> &[f64] {
        dispatch!(self, e => e.state())
    }
    fn set_state(&mut self, x: &[f64]) {
        dispatch!(self, e => e.set_state(x))
    }
    fn weights_changed(&mut self, model: &dyn RecurrentModel) {
        dispatch!(self, e => e.weights_changed(model))
    }
}
