//! Parameter drift schedules: ramps and steps of any plant parameter, several at once.
//!
//! A schedule is evaluated at the integrator's own time, so a ramp changes the plant
//! continuously inside a sample, as a real drift would. The times where a change starts or ends
//! are exposed as breakpoints so the integrator never steps across a kink. Parameters are
//! named as the plant names them ("kA" for reactor 2, "k1" for the quadruple tank); which names
//! exist is the plant's to check ([`super::System::check_drift`]).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How one parameter changes over time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Linear from `from` at `t_start` to `to` at `t_end`; before `t_start` it changes nothing.
    Ramp {
        /// Start of the ramp (s).
        t_start: f64,
        /// End of the ramp (s).
        t_end: f64,
        /// Value the ramp starts from; `None` = the value in force at `t_start`.
        from: Option<f64>,
        /// Value from `t_end` on.
        to: f64,
    },
    /// Jumps to `to` at time `t` (the new value holds from `t` on).
    Step {
        /// Time of the jump (s).
        t: f64,
        /// Value from `t` on.
        to: f64,
    },
}

impl Shape {
    fn start(&self) -> f64 {
        match *self {
            Shape::Ramp { t_start, .. } => t_start,
            Shape::Step { t, .. } => t,
        }
    }

    fn end(&self) -> f64 {
        match *self {
            Shape::Ramp { t_end, .. } => t_end,
            Shape::Step { t, .. } => t,
        }
    }
}

/// One scheduled change of one parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(try_from = "ChangeEntry", into = "ChangeEntry")]
#[schemars(with = "ChangeEntry")]
pub struct Change {
    /// Which plant parameter changes.
    pub parameter: String,
    /// How it changes.
    pub shape: Shape,
}

/// The kind of a change, as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// A linear ramp between `t_start` and `t_end`.
    Ramp,
    /// A jump at `t`.
    Step,
}

/// One `[[drift]]` entry as written in a TOML file: flat, so it reads naturally.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ChangeEntry {
    /// Which plant parameter changes (e.g. "kA" of reactor 2, "k1" of the quadruple tank).
    pub parameter: String,
    /// "ramp" or "step".
    pub shape: ShapeKind,
    /// Ramp only: start time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_start: Option<f64>,
    /// Ramp only: end time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_end: Option<f64>,
    /// Step only: time of the jump (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t: Option<f64>,
    /// Ramp only: value at `t_start` (default: the value in force there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<f64>,
    /// Value after the change.
    pub to: f64,
}

impl TryFrom<ChangeEntry> for Change {
    type Error = String;

    fn try_from(e: ChangeEntry) -> Result<Self, Self::Error> {
        let shape = match e.shape {
            ShapeKind::Ramp => {
                if e.t.is_some() {
                    return Err("a ramp takes t_start and t_end, not t".into());
                }
                match (e.t_start, e.t_end) {
                    (Some(t_start), Some(t_end)) => Shape::Ramp { t_start, t_end, from: e.from, to: e.to },
                    _ => return Err("a ramp needs both t_start and t_end".into()),
                }
            }
            ShapeKind::Step => {
                if e.t_start.is_some() || e.t_end.is_some() || e.from.is_some() {
                    return Err("a step takes t and to only".into());
                }
                match e.t {
                    Some(t) => Shape::Step { t, to: e.to },
                    None => return Err("a step needs t".into()),
                }
            }
        };
        Ok(Change { parameter: e.parameter, shape })
    }
}

impl From<Change> for ChangeEntry {
    fn from(c: Change) -> Self {
        let mut e = ChangeEntry {
            parameter: c.parameter,
            shape: ShapeKind::Step,
            t_start: None,
            t_end: None,
            t: None,
            from: None,
            to: 0.0,
        };
        match c.shape {
            Shape::Ramp { t_start, t_end, from, to } => {
                e.shape = ShapeKind::Ramp;
                e.t_start = Some(t_start);
                e.t_end = Some(t_end);
                e.from = from;
                e.to = to;
            }
            Shape::Step { t, to } => {
                e.t = Some(t);
                e.to = to;
            }
        }
        e
    }
}

/// A set of parameter changes. On one parameter, changes must follow each other in time
/// without overlapping; different parameters may change at the same time.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DriftSchedule {
    /// The changes, in the order they apply to each parameter.
    #[serde(default)]
    pub drift: Vec<Change>,
}

/// Why a drift schedule was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DriftError {
    /// A time or value is NaN or infinite.
    #[error("change {index} ({parameter}): times and values must be finite")]
    NonFinite {
        /// Position of the change in the schedule (0-based).
        index: usize,
        /// Its parameter.
        parameter: String,
    },
    /// A ramp ends before it starts, or a time is negative.
    #[error("change {index} ({parameter}): a ramp needs 0 <= t_start < t_end, a step needs t >= 0")]
    BadInterval {
        /// Position of the change in the schedule (0-based).
        index: usize,
        /// Its parameter.
        parameter: String,
    },
    /// Two changes of the same parameter overlap or are out of order.
    #[error("change {index} ({parameter}) starts before the previous change of {parameter} ends")]
    Overlap {
        /// Position of the later change (0-based).
        index: usize,
        /// Their parameter.
        parameter: String,
    },
}

/// Parameters a drift can change: read and written by name.
pub trait NamedParameters: Clone {
    /// The value of the parameter called `name`; `None` for a name the plant does not have.
    fn get_named(&self, name: &str) -> Option<f64>;
    /// Sets the parameter called `name`; false (and nothing changed) for an unknown name.
    fn set_named(&mut self, name: &str, value: f64) -> bool;
}

impl DriftSchedule {
    /// No drift: the nominal plant throughout.
    pub fn none() -> Self {
        Self::default()
    }

    /// The paper's drift: kA from 0.336 to 0.326, linearly over t in [100, 200] s.
    pub fn paper() -> Self {
        Self {
            drift: vec![Change {
                parameter: "kA".into(),
                shape: Shape::Ramp { t_start: 100.0, t_end: 200.0, from: Some(0.336), to: 0.326 },
            }],
        }
    }

    /// Checks times, values and ordering; every constructor of a usable schedule goes here.
    pub fn validate(self) -> Result<Self, DriftError> {
        for (index, change) in self.drift.iter().enumerate() {
            let parameter = change.parameter.clone();
            let values: Vec<f64> = match &change.shape {
                Shape::Ramp { t_start, t_end, from, to } => {
                    if !(t_start.is_finite() && t_end.is_finite()) {
                        return Err(DriftError::NonFinite { index, parameter });
                    }
                    if *t_start < 0.0 || t_end <= t_start {
                        return Err(DriftError::BadInterval { index, parameter });
                    }
                    from.iter().copied().chain([*to]).collect()
                }
                Shape::Step { t, to } => {
                    if !t.is_finite() {
                        return Err(DriftError::NonFinite { index, parameter });
                    }
                    if *t < 0.0 {
                        return Err(DriftError::BadInterval { index, parameter });
                    }
                    vec![*to]
                }
            };
            if values.iter().any(|v| !v.is_finite()) {
                return Err(DriftError::NonFinite { index, parameter });
            }
            let previous_end = self.drift[..index]
                .iter()
                .filter(|c| c.parameter == parameter)
                .map(|c| c.shape.end())
                .fold(f64::NEG_INFINITY, f64::max);
            if change.shape.start() < previous_end {
                return Err(DriftError::Overlap { index, parameter });
            }
        }
        Ok(self)
    }

    /// The parameters in force at time `t`, starting from `base`.
    pub fn parameters_at<P: NamedParameters>(&self, base: &P, t: f64) -> P {
        self.parameters_between(base, t, t)
    }

    /// The parameters at time `t` seen from inside an integration piece that contains
    /// `inside`: steps are judged at `inside`, so a stage evaluated exactly at a jump (the end
    /// of the piece before it) still sees the value of its own side.
    pub(crate) fn parameters_between<P: NamedParameters>(&self, base: &P, t: f64, inside: f64) -> P {
        let mut p = base.clone();
        for change in &self.drift {
            // A name the plant lacks was refused when the plant was built; it changes nothing.
            let Some(current) = p.get_named(&change.parameter) else { continue };
            let value = match change.shape {
                Shape::Ramp { t_start, t_end, from, to } => {
                    if t <= t_start {
                        current
                    } else if t >= t_end {
                        to
                    } else {
                        let from = from.unwrap_or(current);
                        from + (to - from) * (t - t_start) / (t_end - t_start)
                    }
                }
                Shape::Step { t: t_step, to } => {
                    if inside >= t_step {
                        to
                    } else {
                        current
                    }
                }
            };
            p.set_named(&change.parameter, value);
        }
        p
    }

    /// Times at which some parameter has a kink or a jump, sorted, without duplicates.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut times: Vec<f64> = self.drift.iter().flat_map(|c| [c.shape.start(), c.shape.end()]).collect();
        times.sort_by(f64::total_cmp);
        times.dedup();
        times
    }

    /// True when the schedule changes nothing.
    pub fn is_empty(&self) -> bool {
        self.drift.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::plant::reactor2::Parameters;

    fn ka(s: &DriftSchedule, t: f64) -> f64 {
        s.parameters_at(&Parameters::NOMINAL, t).ka
    }

    #[test]
    fn paper_ramp_is_linear_between_100_and_200_seconds() {
        let s = DriftSchedule::paper().validate().unwrap();
        assert_eq!(ka(&s, 0.0), 0.336);
        assert_eq!(ka(&s, 100.0), 0.336);
        assert!((ka(&s, 150.0) - 0.331).abs() < 1e-15);
        assert_eq!(ka(&s, 200.0), 0.326);
        assert_eq!(ka(&s, 300.0), 0.326);
        assert_eq!(s.breakpoints(), vec![100.0, 200.0]);
    }

    #[test]
    fn steps_and_ramps_compose_on_one_and_several_parameters() {
        let toml = r#"
            [[drift]]
            parameter = "kA"
            shape = "step"
            t = 10.0
            to = 0.3
            [[drift]]
            parameter = "kA"
            shape = "ramp"
            t_start = 20.0
            t_end = 30.0
            to = 0.2
            [[drift]]
            parameter = "T0"
            shape = "step"
            t = 5.0
            to = 320.0
        "#;
        let s: DriftSchedule = toml::from_str(toml).unwrap();
        let s = s.validate().unwrap();
        assert_eq!(ka(&s, 9.99), 0.336);
        assert_eq!(ka(&s, 10.0), 0.3);
        assert!((ka(&s, 25.0) - 0.25).abs() < 1e-15);
        assert_eq!(ka(&s, 31.0), 0.2);
        assert_eq!(s.parameters_at(&Parameters::NOMINAL, 6.0).t0, 320.0);
    }

    #[test]
    fn unknown_parameters_and_overlaps_are_refused() {
        let unknown = "[[drift]]\nparameter = \"kC\"\nshape = \"step\"\nt = 1.0\nto = 2.0\n";
        let unknown = toml::from_str::<DriftSchedule>(unknown).unwrap();
        let err = crate::plant::System::Reactor2.check_drift(&unknown).unwrap_err();
        assert!(err.to_string().contains("kC"), "{err}");
        assert!(crate::plant::System::Quadtank.check_drift(&DriftSchedule::paper()).is_err());
        let overlap = DriftSchedule {
            drift: vec![
                Change {
                    parameter: "kB".into(),
                    shape: Shape::Ramp { t_start: 0.0, t_end: 10.0, from: None, to: 1.0 },
                },
                Change { parameter: "kB".into(), shape: Shape::Step { t: 5.0, to: 2.0 } },
            ],
        };
        assert!(matches!(overlap.validate(), Err(DriftError::Overlap { index: 1, .. })));
        let backwards = DriftSchedule {
            drift: vec![Change {
                parameter: "kB".into(),
                shape: Shape::Ramp { t_start: 10.0, t_end: 10.0, from: None, to: 1.0 },
            }],
        };
        assert!(matches!(backwards.validate(), Err(DriftError::BadInterval { .. })));
    }
}
