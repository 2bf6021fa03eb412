//! The adapter daemon's checkpoint: the adapter's whole state (Θ*, version, window, state
//! estimate), the daemon's counters and last update, and what it must be resumed with.

use super::adapter::CoreCounters;
use crate::adaptation::{AdapterCheckpoint, AdapterConfig};
use crate::messages::Weights;
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Version of the checkpoint format.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;

/// What `lifelong-adapter` writes to `<checkpoint-dir>/<plant>.checkpoint.json` with every
/// update (schema: `schemas/adapter-checkpoint.schema.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ServiceCheckpoint {
    /// [`CHECKPOINT_FORMAT_VERSION`].
    pub format_version: u32,
    /// Model family.
    pub family: String,
    /// [`model_fingerprint`] of the model file the adapter started from: a checkpoint resumes
    /// only the same model.
    pub model_fingerprint: String,
    /// The adapter settings; a checkpoint resumes only the same settings.
    pub config: AdapterConfig,
    /// The adapter's state.
    pub adapter: AdapterCheckpoint,
    /// The daemon's counters.
    pub counters: CoreCounters,
    /// The weights in force, as last published.
    pub latest: Weights,
    /// Run id of the plant's last sample, to tell a restarted plant from a late sample.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<u64>,
}

impl ServiceCheckpoint {
    /// Reads a checkpoint. Checkpoints written before the adapter settings' switched tables
    /// ([`AdapterConfig::SWITCHED`]: the gate, the noise-following prior, probation) were
    /// always written left them out when they were off; such a checkpoint reads as written,
    /// with them off, although a settings file that leaves them out now takes the default's.
    ///
    /// # Errors
    /// A [`serde_json::Error`] saying what in the text is not a checkpoint.
    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        let mut value: serde_json::Value = serde_json::from_str(text)?;
        if let Some(config) = value.get_mut("config").and_then(|c| c.as_object_mut()) {
            for key in AdapterConfig::SWITCHED {
                config.entry(key).or_insert(serde_json::Value::Bool(false));
            }
        }
        serde_json::from_value(value)
    }
}

/// A short fingerprint of a model file's family, weights and normalisation (FNV-1a, 64 bits,
/// hex): two files with the same fingerprint adapt the same way.
pub fn model_fingerprint(file: &ModelFile) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |bytes: &[u8]| {
        for b in bytes {
            hash ^= u64::from(*b);
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    feed(file.model.family().name().as_bytes());
    let n = &file.normalisation;
    let values = file
        .model
        .params()
        .iter()
        .chain(&n.input_min)
        .chain(&n.input_max)
        .chain(&n.output_min)
        .chain(&n.output_max);
    for v in values {
        feed(&v.to_bits().to_le_bytes());
    }
    format!("{hash:016x}")
}
