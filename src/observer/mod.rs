//! State estimators for the recurrent plant models: the hidden state of an LSTM, GRU or ESN is
//! not measured, so the state at a window's start has to be reconstructed from the inputs and
//! the measured outputs.
//!
//! Every estimator follows the same sample-by-sample contract, [`StateEstimator`]: after
//! [`reset`](StateEstimator::reset) the estimate is x̂_0; [`update`](StateEstimator::update)
//! with sample k, that is u_k and the output y_k measured before u_k acts (`y_k = g(x_k)`),
//! moves it to x̂_{k+1}. So [`state`](StateEstimator::state) read *before* feeding sample k is
//! the estimate of x_k, the one a window starting at sample k needs. The model is passed to
//! every call, so an estimator always runs with the weights in force; estimators with a
//! designed gain re-derive it in [`weights_changed`](StateEstimator::weights_changed).
//!
//! NNARX needs none of this: its state is the measured history.
//!
//! # Use in the adapter
//! Build one from an [`EstimatorConfig`] with the model in force, call `reset` at start-up and
//! after a gap, read `state()` when a window starts at the next sample and then `update` with
//! that sample, and call `weights_changed` after an accepted weight update (the next `update`
//! is then made with the new weights). The estimate is continuous across weight updates; a
//! caller that re-simulates a window with the new weights can overwrite it with `set_state`.
//!
//! # Layout
//! * `open_loop`: [`OpenLoop`], x̂⁺ = f(x̂, u), the reference that ignores y.
//! * `lstm_gates`: [`LstmGateObserver`], the Terzi et al. 2021 observer that injects the output
//!   error into the LSTM's three sigmoid gates.
//! * `lstm_gain`: the observer's convergence bound ([`observer_bound`]) and the designs of its
//!   gains ([`LstmGainDesign`]: minimise the bound, or match a Kalman gain).
//! * `kalman`: [`Ekf`], a per-step extended Kalman filter, and [`SteadyStateKalman`], a constant
//!   gain from the Riccati equation of one linearisation (for large states).
//! * `config`: [`EstimatorConfig`] and [`AnyEstimator`], the serialisable choice of estimator.
//! * `compare`: [`compare_estimators`], estimators against a network plant with known state.
//! * `error`: [`ObserverError`].

#![warn(missing_docs)]

mod compare;
mod config;
mod error;
mod kalman;
mod lstm_gain;
mod lstm_gates;
mod open_loop;

#[cfg(test)]
mod tests;

pub use compare::{compare_estimators, ComparisonCase, ComparisonConfig, ComparisonReport, WindowErrors};
pub use config::{AnyEstimator, EstimatorConfig, KalmanConfig, KalmanMode};
pub use error::ObserverError;
pub use kalman::{settle, Ekf, KalmanSettings, SteadyStateKalman};
pub use lstm_gain::{observer_bound, LstmGainDesign, LstmGainMethod, LstmGains, ObserverBound};
pub use lstm_gates::LstmGateObserver;
pub use open_loop::OpenLoop;

use crate::models::RecurrentModel;

/// A recursive state estimator driven sample by sample; see the module documentation for the
/// timing convention.
///
/// Slices are in the model's normalised units. The methods do not validate lengths (this is the
/// per-sample path): `u` must hold `n_inputs` values and `y_measured` `n_outputs`, and the
/// model must have the sizes the estimator was reset or built with. A measurement with a
/// non-finite value is treated as missing: that sample only predicts, x̂⁺ = f(x̂, u).
pub trait StateEstimator: Send + std::fmt::Debug {
    /// Short name for tables (`"open_loop"`, `"lstm_gates"`, `"ekf"`, …).
    fn name(&self) -> &'static str;

    /// Starts again from the model's initial state (and the initial covariance, for the Kalman
    /// filters): after a gap in the data, or at start-up.
    fn reset(&mut self, model: &dyn RecurrentModel);

    /// Moves x̂_k to x̂_{k+1} given u_k and the output y_k measured before u_k acts.
    ///
    /// # Panics
    /// If a slice is shorter than the model's dimensions.
    fn update(&mut self, model: &dyn RecurrentModel, u: &[f64], y_measured: &[f64]);

    /// The current estimate x̂_k, length `n_states`.
    fn state(&self) -> &[f64];

    /// Overrides the estimate with `x` (the Kalman filters keep their covariance), for a caller
    /// that knows better, e.g. after re-simulating a window with new weights.
    ///
    /// # Panics
    /// If `x` does not have the length of [`state`](Self::state).
    fn set_state(&mut self, x: &[f64]);

    /// Tells the estimator that the model's weights changed. The state estimate is kept;
    /// estimators whose gain was designed for the old weights re-derive it. The default does
    /// nothing, right for estimators that read everything from the model at each step.
    fn weights_changed(&mut self, model: &dyn RecurrentModel) {
        let _ = model;
    }
}

/// `true` if every value is finite.
fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}
