//! Why an estimator could not be built.

use crate::models::{Family, ModelError};

/// Why an estimator could not be built or a comparison could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ObserverError {
    /// The estimator exists only for another family (the gate observer is LSTM-only).
    #[error("the {estimator} estimator does not apply to a {family} model")]
    WrongFamily {
        /// The estimator asked for.
        estimator: &'static str,
        /// The model's family.
        family: Family,
    },
    /// A setting is out of range, or gains do not fit the model's sizes.
    #[error("invalid estimator settings: {0}")]
    InvalidSettings(String),
    /// The Riccati iteration did not settle (the linearisation is not detectable from the
    /// outputs, or the noise settings are degenerate).
    #[error("gain design failed: {0}")]
    Design(String),
    /// The model refused an evaluation.
    #[error(transparent)]
    Model(#[from] ModelError),
}
