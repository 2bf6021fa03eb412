//! Recurrent plant models: LSTM, GRU, NNARX and ESN behind one trait.
//!
//! The lifelong-learning loop treats every family the same way: simulate,
//! differentiate a window of outputs with respect to the weights Θ (and the
//! initial state), update Θ, check the stability certificate. This module
//! provides exactly that surface, [`RecurrentModel`], with exact derivatives
//! so the offline trainer and the moving-horizon solver need no automatic
//! differentiation framework.
//!
//! # Layout
//! * `any`: [`AnyModel`], [`ModelConfig`] and the serialized form.
//! * `traits`: the [`RecurrentModel`] trait and its result types; every
//!   method is provided, from a family's equations.
//! * `equations`: what a family writes, its step, readout and step adjoint.
//! * `base`: the sizes and Θ every family holds, built and replaced alike.
//! * `backprop`: reverse-mode sweeps shared by all families.
//! * `lstm`, `lstm_grad`, `lstm_loss`, `lstm_window`: [`Lstm`], its step
//!   adjoint, and its batched loss gradient and window Jacobian.
//! * `esn`: [`Esn`], its reservoir, step adjoint and ridge readout fit.
//! * `gated`: the parameter layout, readout, initialisation and gate
//!   gradients the LSTM and GRU share.
//! * `gru`, `gru_grad`: [`Gru`] and its step adjoint.
//! * `nnarx`, `nnarx_grad`: [`Nnarx`] and its step adjoint.
//! * `init`: the seeded generator used for initial weights.
//! * `linalg`: small row-major kernels and norms.
//! * `error`: [`ModelError`].

#![warn(missing_docs)]

mod any;
mod backprop;
mod base;
mod equations;
mod error;
mod esn;
mod gated;
mod gru;
mod gru_grad;
mod init;
mod linalg;
mod lstm;
mod lstm_grad;
mod lstm_loss;
mod lstm_stability;
mod lstm_window;
mod nnarx;
mod nnarx_grad;
mod traits;

#[cfg(test)]
mod testing;
#[cfg(test)]
mod tests;

pub use any::{AnyModel, ModelConfig, SerializedModel};
pub use error::{ModelError, MAX_DIMENSION};
pub use esn::{Esn, EsnConfig, Reservoir};
pub use gru::{Gru, GruConfig};
pub use init::SplitMix64;
pub use lstm::{Lstm, LstmConfig};
pub use nnarx::{Nnarx, NnarxConfig};
// Where each weight sits, for writing a model in another format (`crate::export`).
pub(crate) use gated::GatedLayout;
pub(crate) use gru::{FG as GRU_RESET, R as GRU_CANDIDATE, Z as GRU_UPDATE};
pub(crate) use lstm::{C as LSTM_CANDIDATE, F as LSTM_FORGET, I as LSTM_INPUT, O as LSTM_OUTPUT};
pub use traits::{
    Family, RecurrentModel, SequenceData, Simulation, StateJacobians, WindowJacobian, Workspace,
};
