//! The messages the services exchange over Zenoh, as JSON: one file per direction, and one
//! [`encode`] / [`decode`] pair so the wire format stays swappable from one place.
//!
//! # Layout
//! * `plant_to_adapter`: [`IoSample`] (`lifelong/<plant>/io`) and [`Truth`]
//!   (`lifelong/<plant>/truth`), published by the simulator (or a real plant).
//! * `adapter_to_subscribers`: [`Weights`] (`lifelong/<plant>/weights` and the
//!   `weights/latest` queryable) and [`Metrics`] (`lifelong/<plant>/metrics`).
//! * `controller_to_plant`: [`PlantCommand`] (`lifelong/<plant>/command` and the
//!   `command/latest` queryable) and [`ControllerMetrics`] (`lifelong/<plant>/mpc/metrics`),
//!   published by the controller; [`LoopMetrics`] (`lifelong/<plant>/sim/metrics`), the
//!   simulator's record of the commands it took.
//! * `fleet_status`: [`FleetStatus`] (`lifelong/<adapter>/fleet`), an adapter process's view of
//!   every plant it serves.
//! * `json`: tolerant number reading, so a NaN or an infinity is reported as such and not as
//!   a syntax error.
//!
//! Decoding checks everything a message promises (dimensions, finiteness, ranges) and says
//! why a message was refused with a [`MessageError`], whose [`MessageError::reason`] is the
//! counter a service increments. Encoding checks the same, so nothing invalid is ever sent.

mod adapter_to_subscribers;
mod controller_to_plant;
mod fleet_status;
mod json;
mod model_in_force;
mod plant_to_adapter;

pub use adapter_to_subscribers::{Metrics, Rejections, Termination, Weights};
pub use controller_to_plant::{
    CommandRefusals, ControllerMetrics, LoopMetrics, PlantCommand, WeightsRefusals,
};
pub use fleet_status::FleetStatus;
pub use model_in_force::ModelInForce;
pub use plant_to_adapter::{IoSample, Truth};

use serde::de::DeserializeOwned;
use serde::Serialize;

/// Version of the message protocol; bumped on any incompatible change of a message.
pub const PROTOCOL_VERSION: u16 = 1;
/// Largest io, truth or metrics payload (bytes) that is decoded at all: a valid sample is a
/// few hundred bytes, so anything past this is refused as malformed before it is parsed, and
/// a flood of huge payloads costs a length check each rather than a parse.
pub const MAX_PAYLOAD_BYTES: usize = 64 * 1024;
/// Largest weights payload (bytes): Θ of the shipped models is at most tens of kilobytes as
/// JSON; this leaves room for much larger models while still bounding a decode.
pub const MAX_WEIGHTS_BYTES: usize = 16 * 1024 * 1024;
/// Oldest protocol version this build reads.
pub const MIN_SUPPORTED_PROTOCOL_VERSION: u16 = 1;
const _: () = assert!(PROTOCOL_VERSION >= MIN_SUPPORTED_PROTOCOL_VERSION);

/// Why a message was refused, as counted in the adapter's metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum RejectReason {
    /// Not JSON, a missing or unknown field, a value of the wrong type or out of its range.
    Malformed,
    /// An array of the wrong length.
    Dimension,
    /// A NaN or an infinity.
    NonFinite,
    /// The same seq as the previous sample.
    Duplicate,
    /// A seq lower than the previous sample's.
    OutOfOrder,
}

impl RejectReason {
    /// Every reason, in the order metrics list them.
    pub const ALL: [RejectReason; 5] = [
        RejectReason::Malformed,
        RejectReason::Dimension,
        RejectReason::NonFinite,
        RejectReason::Duplicate,
        RejectReason::OutOfOrder,
    ];

    /// The name used in metrics and logs.
    pub fn as_str(self) -> &'static str {
        match self {
            RejectReason::Malformed => "malformed",
            RejectReason::Dimension => "dimension",
            RejectReason::NonFinite => "non_finite",
            RejectReason::Duplicate => "duplicate",
            RejectReason::OutOfOrder => "out_of_order",
        }
    }
}

impl std::fmt::Display for RejectReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a message could not be decoded or encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MessageError {
    /// Not JSON, or not this message's fields and types.
    #[error("malformed: {0}")]
    Malformed(String),
    /// An array of the wrong length.
    #[error("{field} has {found} values, expected {expected}")]
    Dimension {
        /// The field.
        field: &'static str,
        /// The length the message needs.
        expected: usize,
        /// The length received.
        found: usize,
    },
    /// A value that is NaN or infinite (`null`, `NaN`, `Infinity` or out of range in the JSON).
    #[error("{field} is not finite")]
    NonFinite {
        /// The field, with the index for arrays.
        field: String,
    },
    /// A payload longer than its message's [`Message::MAX_BYTES`], refused unparsed.
    #[error("malformed: {size} bytes, more than the {limit} allowed")]
    TooLarge {
        /// The payload's length (bytes).
        size: usize,
        /// The limit (bytes).
        limit: usize,
    },
    /// A value outside its domain.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

impl MessageError {
    /// The counter this error falls under.
    pub fn reason(&self) -> RejectReason {
        match self {
            MessageError::Malformed(_) | MessageError::TooLarge { .. } | MessageError::Invalid { .. } => {
                RejectReason::Malformed
            }
            MessageError::Dimension { .. } => RejectReason::Dimension,
            MessageError::NonFinite { .. } => RejectReason::NonFinite,
        }
    }
}

/// A message of the protocol: what its JSON form is, and the checks a decoded or encoded
/// message must pass.
pub trait Message: Sized + Serialize {
    /// The form read from JSON before the checks: numbers that may be missing (NaN) and arrays
    /// of any length. The message itself serialises to the same JSON.
    type Wire: DeserializeOwned;

    /// Longest payload decoded (bytes); a longer one is refused as [`MessageError::TooLarge`].
    const MAX_BYTES: usize = MAX_PAYLOAD_BYTES;

    /// Checks a wire form and turns it into the message.
    ///
    /// # Errors
    /// [`MessageError`] naming the first field that is wrong.
    fn from_wire(wire: Self::Wire) -> Result<Self, MessageError>;
}

/// Encodes a message as JSON after checking it, so that an invalid message is never sent.
///
/// # Errors
/// [`MessageError`] if the message does not pass its own checks (a non-finite value, say).
pub fn encode<M: Message>(message: &M) -> Result<Vec<u8>, MessageError> {
    let text = serde_json::to_vec(message).map_err(|e| MessageError::Malformed(e.to_string()))?;
    // Checking the decoded form checks exactly what a receiver will check.
    decode::<M>(&text)?;
    Ok(text)
}

/// Decodes and checks a message.
///
/// # Errors
/// [`MessageError`]: a payload over [`Message::MAX_BYTES`], malformed JSON, a wrong dimension,
/// a non-finite value, or a value out of its domain.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, MessageError> {
    if bytes.len() > M::MAX_BYTES {
        return Err(MessageError::TooLarge { size: bytes.len(), limit: M::MAX_BYTES });
    }
    let text = std::str::from_utf8(bytes).map_err(|e| MessageError::Malformed(format!("not UTF-8: {e}")))?;
    if !text.trim_start().starts_with('{') {
        // serde would also read a struct from an array of its fields; the protocol has objects only.
        return Err(MessageError::Malformed("expected a JSON object".into()));
    }
    let text = json::non_finite_to_null(text);
    let wire: M::Wire = serde_json::from_str(&text).map_err(|e| {
        let message = e.to_string();
        if message.starts_with("number out of range") {
            MessageError::NonFinite { field: format!("a number ({message})") }
        } else {
            MessageError::Malformed(bounded(message))
        }
    })?;
    M::from_wire(wire)
}

/// Longest parser message kept [chars]: serde quotes an unknown field's name, which a hostile
/// payload can make as long as the payload, and the message goes to the log.
const MAX_DETAIL_CHARS: usize = 200;

/// `message` cut to [`MAX_DETAIL_CHARS`], marked as cut.
fn bounded(message: String) -> String {
    match message.char_indices().nth(MAX_DETAIL_CHARS) {
        Some((at, _)) => format!("{}… ({} bytes in all)", &message[..at], message.len()),
        None => message,
    }
}

/// Checks that every value of `values` is present and finite and that there are `expected`
/// of them (any number if `None`).
pub(crate) fn finite_values(
    field: &'static str,
    values: &[Option<f64>],
    expected: Option<usize>,
) -> Result<Vec<f64>, MessageError> {
    if let Some(expected) = expected {
        if values.len() != expected {
            return Err(MessageError::Dimension { field, expected, found: values.len() });
        }
    }
    values
        .iter()
        .enumerate()
        .map(|(i, v)| match v {
            Some(v) if v.is_finite() => Ok(*v),
            _ => Err(MessageError::NonFinite { field: format!("{field}[{i}]") }),
        })
        .collect()
}

/// Checks one number that must be present and finite.
pub(crate) fn finite(field: &'static str, value: Option<f64>) -> Result<f64, MessageError> {
    match value {
        Some(v) if v.is_finite() => Ok(v),
        _ => Err(MessageError::NonFinite { field: field.to_string() }),
    }
}

#[cfg(test)]
mod tests;
