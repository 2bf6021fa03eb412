//! The model in force, `lifelong/<plant>/model` queryable: the whole model file (signals,
//! normalisation, family and sizes) with the weights in force, so that a subscriber in any
//! language can run the model it receives, then follow it with the `weights` messages.

use super::plant_to_adapter::non_negative_time;
use super::{Message, MessageError, MAX_WEIGHTS_BYTES};
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The answer to a `model` query.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ModelInForce {
    /// Version of the weights in force (0: the model file's own).
    pub version: u64,
    /// Seq of the last sample of the window that produced them (0 for version 0).
    pub seq_end: u64,
    /// Plant time of that sample (s).
    pub t: f64,
    /// The model file, its `theta` the weights in force (schemas/model.schema.json).
    #[schemars(with = "serde_json::Value")]
    pub file: ModelFile,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[doc(hidden)]
pub struct ModelInForceWire {
    version: u64,
    seq_end: u64,
    t: Option<f64>,
    file: serde_json::Value,
}

impl Message for ModelInForce {
    type Wire = ModelInForceWire;
    const MAX_BYTES: usize = MAX_WEIGHTS_BYTES;

    fn from_wire(wire: ModelInForceWire) -> Result<Self, MessageError> {
        let t = non_negative_time(wire.t)?;
        let file = ModelFile::from_json(&wire.file.to_string())
            .map_err(|e| MessageError::Invalid { field: "file", reason: e.to_string() })?;
        if file.model.params().iter().any(|v| !v.is_finite()) {
            return Err(MessageError::NonFinite { field: "file.model.theta".into() });
        }
        Ok(Self { version: wire.version, seq_end: wire.seq_end, t, file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{decode, encode, RejectReason};

    #[test]
    fn the_model_in_force_round_trips_and_a_bad_file_is_refused() {
        let file = ModelFile::from_json(include_str!("../../models/gru.json")).unwrap();
        let message = ModelInForce { version: 4, seq_end: 1040, t: 104.0, file };
        let bytes = encode(&message).unwrap();
        let back: ModelInForce = decode(&bytes).unwrap();
        assert_eq!((back.version, back.seq_end, back.t), (4, 1040, 104.0));
        assert_eq!(back.file.model.params(), message.file.model.params());
        assert_eq!(back.file.signals, message.file.signals);
        let mut value: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        value["file"]["model"]["theta"].as_array_mut().unwrap().pop();
        let err = decode::<ModelInForce>(value.to_string().as_bytes()).unwrap_err();
        assert_eq!(err.reason(), RejectReason::Malformed, "{err}");
    }
}
