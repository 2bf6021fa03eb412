//! The standalone window problem file: one moving-horizon problem with the model it is posed on,
//! so that it can be solved, timed and compared anywhere (`lifelong mhe`).
//! Schema: `schemas/window-problem.schema.json`.

use super::problem::{ProblemError, WindowProblem};
use crate::model_file::{ModelFile, ModelFileError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Version of the window problem format.
pub const PROBLEM_FORMAT_VERSION: u32 = 1;

/// A window problem and its model.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WindowProblemFile {
    /// [`PROBLEM_FORMAT_VERSION`].
    pub format_version: u32,
    /// The model; its Θ is the prior Θ*_{k-N}.
    pub model: ModelFile,
    /// N.
    pub horizon: usize,
    /// μ.
    pub mu: f64,
    /// Seq of the window's last sample in the run it was taken from.
    pub seq_end: u64,
    /// The problem.
    pub problem: WindowProblem,
}

/// Why a window problem file was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProblemFileError {
    /// Not JSON, truncated, or wrong fields.
    #[error("not a valid window problem file: {0}")]
    Format(String),
    /// Another format version.
    #[error("window problem format_version {0} is not supported (expected {PROBLEM_FORMAT_VERSION})")]
    Version(u32),
    /// The embedded model is refused.
    #[error("model: {0}")]
    Model(#[from] ModelFileError),
    /// The problem does not fit the model.
    #[error("problem: {0}")]
    Problem(#[from] ProblemError),
}

impl WindowProblemFile {
    /// Parses and checks a window problem file.
    ///
    /// # Errors
    /// [`ProblemFileError`] naming what is wrong.
    pub fn from_json(text: &str) -> Result<Self, ProblemFileError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ProblemFileError::Format(e.to_string()))?;
        let version = value.get("format_version").and_then(|v| v.as_u64()).unwrap_or(0) as u32;
        if version != PROBLEM_FORMAT_VERSION {
            return Err(ProblemFileError::Version(version));
        }
        let model_text = value.get("model").map(|m| m.to_string()).unwrap_or_default();
        ModelFile::from_json(&model_text)?;
        let file: WindowProblemFile =
            serde_json::from_value(value).map_err(|e| ProblemFileError::Format(e.to_string()))?;
        file.problem.validate(&file.model.model)?;
        Ok(file)
    }

    /// The file's JSON text.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }
}
