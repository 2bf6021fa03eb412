//! What a plant publishes: one input/output sample per sampling period, and (from the
//! simulator) the true values of its drifting parameters.

use super::{finite, finite_values, Message, MessageError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One sample, `lifelong/<plant>/io`: u_k and y_k (measured before u_k acts) in physical
/// units, in the order of the plant's signal description (for reactor 2
/// `u = [H1, xA1, xB1, T1, F20, Q2]`, `y = [H2, xA2, xB2, T2]`). The message checks that every
/// value is finite; the adapter checks the lengths against its model.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct IoSample {
    /// Sequence number; consecutive samples differ by one.
    pub seq: u64,
    /// Plant time of the sample (s), finite and >= 0.
    pub t: f64,
    /// Input, at least one finite value.
    #[schemars(length(min = 1))]
    pub u: Vec<f64>,
    /// Output, at least one finite value.
    #[schemars(length(min = 1))]
    pub y: Vec<f64>,
    /// Identifies one run of the plant's publisher (the simulator draws a new one at every
    /// start): when it changes, the plant restarted, and seq may start again from anywhere.
    /// Optional; without it a seq lower than the last one is refused as out of order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[doc(hidden)]
pub struct IoSampleWire {
    seq: u64,
    t: Option<f64>,
    u: Vec<Option<f64>>,
    y: Vec<Option<f64>>,
    #[serde(default)]
    run: Option<u64>,
}

impl Message for IoSample {
    type Wire = IoSampleWire;

    fn from_wire(wire: IoSampleWire) -> Result<Self, MessageError> {
        let t = non_negative_time(wire.t)?;
        let u = finite_values("u", &wire.u, None)?;
        let y = finite_values("y", &wire.y, None)?;
        for (field, values) in [("u", &u), ("y", &y)] {
            if values.is_empty() {
                return Err(MessageError::Dimension { field, expected: 1, found: 0 });
            }
        }
        Ok(Self { seq: wire.seq, t, u, y, run: wire.run })
    }
}

/// The simulator's true parameters at a sample, `lifelong/<plant>/truth`: the ones its drift
/// schedule changes (kA in the paper's scenario).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct Truth {
    /// Seq of the io sample these values hold for.
    pub seq: u64,
    /// Plant time (s).
    pub t: f64,
    /// Parameter values by the plant's names, at least one, all finite.
    pub params: BTreeMap<String, f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[doc(hidden)]
pub struct TruthWire {
    seq: u64,
    t: Option<f64>,
    params: BTreeMap<String, Option<f64>>,
}

impl Message for Truth {
    type Wire = TruthWire;

    fn from_wire(wire: TruthWire) -> Result<Self, MessageError> {
        let t = non_negative_time(wire.t)?;
        if wire.params.is_empty() {
            return Err(MessageError::Invalid { field: "params", reason: "no parameter".into() });
        }
        let mut params = BTreeMap::new();
        for (name, value) in wire.params {
            match value {
                Some(v) if v.is_finite() => params.insert(name, v),
                _ => return Err(MessageError::NonFinite { field: format!("params.{name}") }),
            };
        }
        Ok(Self { seq: wire.seq, t, params })
    }
}

pub(super) fn non_negative_time(t: Option<f64>) -> Result<f64, MessageError> {
    let t = finite("t", t)?;
    if t < 0.0 {
        return Err(MessageError::Invalid { field: "t", reason: format!("negative time {t}") });
    }
    Ok(t)
}
