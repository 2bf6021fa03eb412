//! Offline training of the recurrent models on normalised sequences: the open-loop simulation
//! error after a washout, minimised as in Terzi et al. 2021.
//!
//! # Layout
//! * `config`: [`TrainingConfig`], the settings and their defaults.
//! * `objective`: losses and gradients over many sequences, in parallel, deterministic.
//! * `optimisers`: Adam and L-BFGS.
//! * `trainer`: the loop: [`train`], progress reports, early stopping, the polish.
//! * `readout`: the echo state network's closed-form readout fit.

mod config;
mod objective;
mod optimisers;
mod readout;
mod trainer;

pub use config::{TrainingConfig, TrainingSettingsError};
pub use objective::{loss_and_gradient, simulation_loss, whole, Series, Window};
pub(crate) use optimisers::{axpy, dot};
pub use optimisers::{wolfe_line_search, Adam, Lbfgs, LbfgsPoint, LineSearchStep};
pub use readout::{fit_esn_readout, RIDGE_GRID};
pub use trainer::{
    split_validation, train, Control, Observer, Phase, Progress, Silent, StopReason, TrainingError,
    TrainingOutcome,
};

#[cfg(test)]
mod tests;
