//! Why a controller could not be set up or a call was refused.

use crate::models::ModelError;
use crate::observer::ObserverError;

/// Why a control section was refused, a controller could not be built, or a call had the wrong
/// shape. Numerical trouble inside a step is not an error: the step holds the last command and
/// says why in its [`SolveStatus`](super::SolveStatus).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// Not TOML, or fields missing, unknown or mistyped.
    #[error("not a valid control section: {0}")]
    Format(String),
    /// A manipulated input names no input of the plant.
    #[error("no input named '{0}'")]
    UnknownInput(String),
    /// A controlled output names no output of the plant.
    #[error("no output named '{0}'")]
    UnknownOutput(String),
    /// A signal is listed twice.
    #[error("'{0}' is listed twice")]
    Duplicate(String),
    /// No manipulated input or no controlled output.
    #[error("a controller needs at least one {0}")]
    Empty(&'static str),
    /// Limits that are not finite, inverted, or a negative rate.
    #[error("limits of '{name}': {problem}")]
    BadLimits {
        /// The signal.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// A weight that is not finite or not of the required sign.
    #[error("weight of '{name}' must be finite and {required}, found {value}")]
    BadWeight {
        /// The signal.
        name: String,
        /// "> 0" or ">= 0".
        required: &'static str,
        /// The value given.
        value: f64,
    },
    /// Horizon, moves or blocks that do not fit together.
    #[error("horizon: {0}")]
    BadHorizon(String),
    /// Another setting is out of range.
    #[error("invalid setting: {0}")]
    BadSetting(String),
    /// The initial input lies outside the limits the controller must respect.
    #[error("initial value {value} of '{name}' is outside its limits [{min}, {max}]")]
    InitialOutOfBounds {
        /// The input.
        name: String,
        /// Its initial value.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// A slice handed to the controller has the wrong length.
    #[error("{what}: expected {expected} values, found {found}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Length required.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// The estimator could not be built.
    #[error(transparent)]
    Estimator(#[from] ObserverError),
    /// The model refused an evaluation.
    #[error(transparent)]
    Model(#[from] ModelError),
}
