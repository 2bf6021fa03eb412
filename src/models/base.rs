//! What every family holds besides its equations: the signal sizes and Θ.
//!
//! Building a model from its configuration, reading Θ and replacing it are
//! the same for every family, so they are written once here; a family only
//! says, through [`SizeConfig`], which sizes it accepts and how long its state
//! and Θ are for them.

use super::error::{check_finite_len, ModelError};
use super::traits::Family;

/// A family's size configuration, as far as the shared construction needs it.
pub(crate) trait SizeConfig {
    /// The family this configures.
    const FAMILY: Family;
    /// Refuses sizes outside the family's range.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the family and the sizes.
    fn check(&self, n_inputs: usize, n_outputs: usize) -> Result<(), ModelError>;
    /// Length of the state for valid sizes.
    fn state_len(&self, n_inputs: usize, n_outputs: usize) -> usize;
    /// Length of Θ for valid sizes.
    fn param_len(&self, n_inputs: usize, n_outputs: usize) -> usize;
}

/// The family, the sizes and the trainable parameters Θ of a model.
///
/// The sizes are fixed at construction, so only Θ ever changes, and only
/// through [`set_params`](Self::set_params), which keeps its length and
/// finiteness.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelBase {
    pub(crate) family: Family,
    pub(crate) n_inputs: usize,
    pub(crate) n_outputs: usize,
    pub(crate) n_states: usize,
    pub(crate) theta: Vec<f64>,
}

impl ModelBase {
    /// Checked sizes and Θ = 0, to be drawn or fitted by the family.
    ///
    /// # Errors
    /// As [`SizeConfig::check`].
    pub(crate) fn zeros<C: SizeConfig>(
        config: &C,
        n_inputs: usize,
        n_outputs: usize,
    ) -> Result<Self, ModelError> {
        config.check(n_inputs, n_outputs)?;
        let theta = vec![0.0; config.param_len(n_inputs, n_outputs)];
        Ok(Self::sized(config, n_inputs, n_outputs, theta))
    }

    /// Checked sizes and the given Θ.
    ///
    /// # Errors
    /// As [`SizeConfig::check`], and [`ModelError`] if `theta` has the wrong
    /// length or non-finite entries.
    pub(crate) fn with_params<C: SizeConfig>(
        config: &C,
        n_inputs: usize,
        n_outputs: usize,
        theta: &[f64],
    ) -> Result<Self, ModelError> {
        config.check(n_inputs, n_outputs)?;
        check_finite_len("parameters", theta, config.param_len(n_inputs, n_outputs))?;
        Ok(Self::sized(config, n_inputs, n_outputs, theta.to_vec()))
    }

    fn sized<C: SizeConfig>(config: &C, n_inputs: usize, n_outputs: usize, theta: Vec<f64>) -> Self {
        let n_states = config.state_len(n_inputs, n_outputs);
        Self { family: C::FAMILY, n_inputs, n_outputs, n_states, theta }
    }

    /// Replaces Θ, leaving it unchanged if `theta` is refused.
    ///
    /// # Errors
    /// [`ModelError::DimensionMismatch`] or [`ModelError::NonFinite`].
    pub(crate) fn set_params(&mut self, theta: &[f64]) -> Result<(), ModelError> {
        check_finite_len("parameters", theta, self.theta.len())?;
        self.theta.copy_from_slice(theta);
        Ok(())
    }
}
