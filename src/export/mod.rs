//! Models out: a model file written in an interchange format that other tools run, and the
//! check vector that says whether they run it as lifelong does.
//!
//! The export writes bytes and does no I/O (the command and the adapter write or send them),
//! and depends on nothing of the network, the terminal or plotting, so it moves with the core
//! library.
//!
//! # Layout
//! * [`onnx`]: the one-step function as an ONNX graph.
//! * [`check_vector`]: lifelong's own simulation of a model on a test sequence, in the units
//!   the exported graph takes, for checking a runtime against it.

pub mod check_vector;
pub mod onnx;

use std::str::FromStr;

/// The interchange formats a model can be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ExportFormat {
    /// ONNX, see [`onnx`].
    Onnx,
}

impl ExportFormat {
    /// Every format, by name.
    pub const ALL: [(&'static str, ExportFormat); 1] = [("onnx", ExportFormat::Onnx)];

    /// The format's name, as the command and the adapter's `format` parameter take it.
    pub fn name(self) -> &'static str {
        match self {
            ExportFormat::Onnx => "onnx",
        }
    }
}

impl FromStr for ExportFormat {
    type Err = ExportError;

    fn from_str(name: &str) -> Result<Self, ExportError> {
        Self::ALL
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, f)| *f)
            .ok_or_else(|| ExportError::UnknownFormat { name: name.to_string() })
    }
}

/// Why a model was not written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// No such format.
    #[error("unknown export format '{name}' (known: onnx)")]
    UnknownFormat {
        /// The name asked for.
        name: String,
    },
    /// The model is too large for the format to hold.
    #[error("this {family} model needs {bytes} bytes of constants, over the format's limit of {limit} bytes (protobuf messages stay under 2 GiB)", limit = onnx::MAX_BYTES)]
    TooLarge {
        /// The model's family.
        family: String,
        /// The bytes it would need.
        bytes: u64,
    },
    /// The model refused the check vector's inputs.
    #[error(transparent)]
    Model(#[from] crate::models::ModelError),
}

/// `file`'s model in `format`, `normalised` or in physical units, with `weights_version` in its
/// metadata.
///
/// # Errors
/// [`ExportError`] if the format cannot hold the model.
pub fn export(
    file: &crate::model_file::ModelFile,
    format: ExportFormat,
    normalised: bool,
    weights_version: u64,
) -> Result<Vec<u8>, ExportError> {
    match format {
        ExportFormat::Onnx => onnx::to_bytes(file, &onnx::OnnxOptions { normalised, weights_version }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_known_by_name_and_an_unknown_one_is_named_in_the_error() {
        assert_eq!("onnx".parse::<ExportFormat>(), Ok(ExportFormat::Onnx));
        assert_eq!(ExportFormat::Onnx.name(), "onnx");
        let err = "tflite".parse::<ExportFormat>().unwrap_err();
        assert_eq!(err.to_string(), "unknown export format 'tflite' (known: onnx)");
    }
}
