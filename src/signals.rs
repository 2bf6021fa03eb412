//! The signal description: what a plant's inputs and outputs are called, their units, their
//! ranges and the sampling time. One description travels from the data (`dataset.json`) into
//! the model file and from there to every command and service, so that nothing below the
//! simulators needs to know which plant it serves.
//!
//! Written by hand as TOML (schema: `schemas/signals.schema.json`):
//!
//! ```toml
//! name = "mytank"
//! tau = 2.0
//! [[inputs]]
//! name = "v1"
//! unit = "V"
//! min = 2.0
//! max = 4.0
//! [[outputs]]
//! name = "h1"
//! unit = "cm"
//! ```

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Column name of the time when a description names none.
pub const DEFAULT_TIME_COLUMN: &str = "t";

/// One input or output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Signal {
    /// Name, also the CSV column and the key of per-output results.
    pub name: String,
    /// Physical unit, for people and plots.
    #[serde(default)]
    pub unit: String,
    /// Lowest value: for an input, the one the normalisation maps to -1 (an input without a
    /// range takes the training data's extremes); for an output, informative.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Highest value, mapped to +1 for an input.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

impl Signal {
    fn named(name: &str, unit: &str, range: Option<(f64, f64)>) -> Self {
        Self { name: name.into(), unit: unit.into(), min: range.map(|r| r.0), max: range.map(|r| r.1) }
    }

    /// The range, when both ends are given.
    pub fn range(&self) -> Option<(f64, f64)> {
        self.min.zip(self.max)
    }
}

/// A plant's signals: name, sampling time, inputs and outputs in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Signals {
    /// The plant's name (a kind of plant, not one instance of it).
    pub name: String,
    /// Sampling time τ (s).
    pub tau: f64,
    /// The time column of CSV logs; `t` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_column: Option<String>,
    /// Inputs u, in the model's order.
    pub inputs: Vec<Signal>,
    /// Measured outputs y, in the model's order.
    pub outputs: Vec<Signal>,
}

/// Why a signal description was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SignalsError {
    /// Not TOML, or fields missing, unknown or mistyped (line and column included).
    #[error("not a valid signal description: {0}")]
    Format(String),
    /// The plant's name is empty.
    #[error("the plant's name is empty")]
    EmptyName,
    /// τ is not a positive finite number.
    #[error("tau must be a positive number of seconds, found {0}")]
    BadTau(f64),
    /// No input or no output.
    #[error("a plant needs at least one {0}")]
    NoSignals(&'static str),
    /// A signal's name is empty, clashes with another or with the time column.
    #[error("{kind} {index}: {problem}")]
    BadName {
        /// "input" or "output".
        kind: &'static str,
        /// 1-based position among its kind.
        index: usize,
        /// What is wrong with the name.
        problem: String,
    },
    /// A range with one end only, an end that is not finite, or min >= max.
    #[error("{kind} '{name}': {problem}")]
    BadRange {
        /// "input" or "output".
        kind: &'static str,
        /// The signal's name.
        name: String,
        /// What is wrong with the range.
        problem: &'static str,
    },
}

impl Signals {
    /// Parses and checks a TOML description.
    ///
    /// # Errors
    /// [`SignalsError`] naming the first problem.
    pub fn from_toml(text: &str) -> Result<Self, SignalsError> {
        let signals: Signals = toml::from_str(text).map_err(|e| SignalsError::Format(e.to_string()))?;
        signals.validate()
    }

    /// Checks names, τ and ranges; every description that reaches the pipeline went through it.
    ///
    /// # Errors
    /// [`SignalsError`] naming the first problem.
    pub fn validate(self) -> Result<Self, SignalsError> {
        if self.name.trim().is_empty() {
            return Err(SignalsError::EmptyName);
        }
        if !(self.tau.is_finite() && self.tau > 0.0) {
            return Err(SignalsError::BadTau(self.tau));
        }
        if self.inputs.is_empty() {
            return Err(SignalsError::NoSignals("input"));
        }
        if self.outputs.is_empty() {
            return Err(SignalsError::NoSignals("output"));
        }
        let time = self.time_column();
        let mut seen: Vec<&str> = Vec::new();
        let all = self.inputs.iter().map(|s| ("input", s)).enumerate();
        let all = all.chain(self.outputs.iter().map(|s| ("output", s)).enumerate());
        for (index, (kind, signal)) in all {
            let name = signal.name.as_str();
            let problem = if name.trim().is_empty() || name.trim() != name {
                Some(format!("name '{name}' is empty or has spaces around it"))
            } else if name.contains(',') {
                Some(format!("name '{name}' contains a comma, which CSV headers cannot hold"))
            } else if name == time {
                Some(format!("name '{name}' is the time column's"))
            } else if name == "avg" {
                Some("name 'avg' is taken by the average of every output's error".into())
            } else if seen.contains(&name) {
                Some(format!("name '{name}' is used twice"))
            } else {
                None
            };
            if let Some(problem) = problem {
                return Err(SignalsError::BadName { kind, index: index + 1, problem });
            }
            seen.push(name);
            let bad = |problem| SignalsError::BadRange { kind, name: name.into(), problem };
            match (signal.min, signal.max) {
                (None, None) => {}
                (Some(lo), Some(hi)) => {
                    if !(lo.is_finite() && hi.is_finite()) {
                        return Err(bad("min and max must be finite"));
                    }
                    if lo >= hi {
                        return Err(bad("min must be below max"));
                    }
                }
                _ => return Err(bad("give both min and max, or neither")),
            }
        }
        Ok(self)
    }

    /// The name of the time column of CSV logs.
    pub fn time_column(&self) -> &str {
        self.time_column.as_deref().unwrap_or(DEFAULT_TIME_COLUMN)
    }

    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.inputs.len()
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Input names, in order.
    pub fn input_names(&self) -> Vec<&str> {
        self.inputs.iter().map(|s| s.name.as_str()).collect()
    }

    /// Output names, in order.
    pub fn output_names(&self) -> Vec<&str> {
        self.outputs.iter().map(|s| s.name.as_str()).collect()
    }

    /// Time of sample k, t_k = k τ. When 1/τ is a whole number the product is taken as a
    /// quotient, k / (1/τ), which is exact where k · 0.1 is not (3 · 0.1 ≠ 0.3).
    pub fn sample_time(&self, k: usize) -> f64 {
        let rate = 1.0 / self.tau;
        if rate >= 1.0 && (rate - rate.round()).abs() < 1e-9 {
            k as f64 / rate.round()
        } else {
            k as f64 * self.tau
        }
    }

    /// Reactor 2 of the paper: inputs with the excitation's ranges, outputs = states.
    pub fn reactor2() -> Self {
        let range = |lo, hi| Some((lo, hi));
        Self {
            name: "reactor2".into(),
            tau: 0.1,
            time_column: None,
            inputs: vec![
                Signal::named("H1", "m", range(20.0, 30.0)),
                Signal::named("xA1", "wt%", range(0.5, 0.7)),
                Signal::named("xB1", "wt%", range(0.25, 0.45)),
                Signal::named("T1", "K", range(400.0, 440.0)),
                Signal::named("F20", "kg/s", range(3.0, 7.0)),
                Signal::named("Q2", "kW", range(-200.0, 200.0)),
            ],
            outputs: vec![
                Signal::named("H2", "m", None),
                Signal::named("xA2", "wt%", None),
                Signal::named("xB2", "wt%", None),
                Signal::named("T2", "K", None),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TANK: &str = r#"
name = "mytank"
tau = 2.0
[[inputs]]
name = "v1"
unit = "V"
min = 2.0
max = 4.0
[[outputs]]
name = "h1"
unit = "cm"
"#;

    #[test]
    fn the_issue_example_parses_and_times_are_exact() {
        let s = Signals::from_toml(TANK).unwrap();
        assert_eq!((s.n_inputs(), s.n_outputs(), s.time_column()), (1, 1, "t"));
        assert_eq!(s.inputs[0].range(), Some((2.0, 4.0)));
        assert_eq!(s.sample_time(3), 6.0);
        let r = Signals::reactor2();
        assert_eq!(r.sample_time(3), 0.3);
        assert_eq!(r.output_names(), ["H2", "xA2", "xB2", "T2"]);
        assert_eq!(Signals::reactor2().validate().unwrap(), r);
    }

    #[test]
    fn bad_descriptions_say_what_is_wrong() {
        let err = |text: &str| Signals::from_toml(text).unwrap_err();
        assert!(matches!(err(&TANK.replace("2.0\n[[inputs]]", "0\n[[inputs]]")), SignalsError::BadTau(_)));
        assert!(matches!(err(&TANK.replace("\"h1\"", "\"v1\"")), SignalsError::BadName { index: 1, .. }));
        assert!(matches!(err(&TANK.replace("\"h1\"", "\"t\"")), SignalsError::BadName { .. }));
        assert!(matches!(err(&TANK.replace("max = 4.0", "max = 1.0")), SignalsError::BadRange { .. }));
        assert!(matches!(err(&TANK.replace("max = 4.0\n", "")), SignalsError::BadRange { .. }));
        assert!(matches!(
            err(&TANK.replace("unit = \"cm\"", "unit = \"cm\"\ncolour = 1")),
            SignalsError::Format(_)
        ));
        let no_output = TANK.split("[[outputs]]").next().unwrap();
        assert!(matches!(err(no_output), SignalsError::Format(_)), "outputs is required");
        let empty = TANK
            .replace("[[outputs]]\nname = \"h1\"\nunit = \"cm\"\n", "")
            .replace("tau = 2.0", "tau = 2.0\noutputs = []");
        assert_eq!(err(&empty), SignalsError::NoSignals("output"));
    }
}
