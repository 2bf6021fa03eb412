//! Typed errors for model construction, parameter updates and loading.
//!
//! Every check that can fail on caller-supplied data (a wrong slice length, a
//! non-finite weight, a corrupted file) returns a [`ModelError`] instead of
//! panicking, because models are loaded from disk and updated online by
//! solvers whose output is not trusted blindly.

use thiserror::Error;

/// Why a model operation was refused.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A slice or matrix had the wrong length for this model.
    #[error("{what}: expected length {expected}, got {actual}")]
    DimensionMismatch {
        /// Which argument or field was wrong.
        what: &'static str,
        /// The length the model needs.
        expected: usize,
        /// The length that was supplied.
        actual: usize,
    },
    /// A value that must be finite was NaN or infinite.
    #[error("{what} contains a non-finite value at index {index}")]
    NonFinite {
        /// Which argument or field held the value.
        what: &'static str,
        /// Position of the first offending value.
        index: usize,
    },
    /// A sequence had no samples, or none left after the washout.
    #[error("sequence of {samples} samples is too short for a washout of {washout}")]
    SequenceTooShort {
        /// Number of samples supplied.
        samples: usize,
        /// Number of leading samples excluded from the loss.
        washout: usize,
    },
    /// A configuration value is out of range (zero units, bad density, ...).
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// A serialized model is inconsistent (family/fixed-data mismatch, bad JSON).
    #[error("invalid serialized model: {0}")]
    InvalidFormat(String),
    /// A linear solve failed (for example a singular ridge system).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// Largest accepted size (units, inputs, outputs, lag, layer width). Far
/// beyond any plant model, and small enough that parameter counts computed
/// from sizes read from a file cannot overflow.
pub const MAX_DIMENSION: usize = 1 << 20;

/// `true` if every size is in `1..=MAX_DIMENSION`.
pub(crate) fn sizes_ok(sizes: &[usize]) -> bool {
    sizes.iter().all(|&s| (1..=MAX_DIMENSION).contains(&s))
}

/// Checks that `values` has `expected` entries, all finite.
pub(crate) fn check_finite_len(
    what: &'static str,
    values: &[f64],
    expected: usize,
) -> Result<(), ModelError> {
    check_len(what, values.len(), expected)?;
    check_finite(what, values)
}

/// Checks a length.
pub(crate) fn check_len(what: &'static str, actual: usize, expected: usize) -> Result<(), ModelError> {
    if actual == expected {
        Ok(())
    } else {
        Err(ModelError::DimensionMismatch { what, expected, actual })
    }
}

/// Checks that every value is finite.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), ModelError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(ModelError::NonFinite { what, index }),
    }
}
