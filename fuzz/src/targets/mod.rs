//! The decoders fuzzed, one module per kind of input, each a [`Target`]: its valid inputs (made
//! by the library itself), the library entry point a service or the CLI calls on outside bytes,
//! and the invariants an accepted input must keep.
//!
//! # Layout
//! * `messages`: the Zenoh messages (io sample, weights, command, the model in force).
//! * `settings`: an adapter service's settings file.
//! * `signals`: a plant's signal description.
//! * `scenario`: a scenario file.
//! * `csv`: a CSV log imported as a dataset.
//! * `mcap`: a recording read back (and imported).
//! * `checkpoint`: an adapter checkpoint restored into a core.
//! * `sim`: the simulated runs the corpora are made from.

mod checkpoint;
mod csv;
mod mcap;
mod messages;
mod scenario;
mod settings;
mod signals;
mod sim;

use crate::mutate::Format;

/// What a decoder made of one input.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Refused with an error, as it should be for an input it cannot take.
    Refused,
    /// Accepted, and every invariant held.
    Accepted,
    /// Accepted, but what it returned breaks an invariant (named): a bug.
    Broken(String),
}

impl Verdict {
    /// `Accepted` if the invariants (`Ok`) held, else `Broken` with the first that did not.
    pub fn from_invariants(held: Result<(), String>) -> Self {
        match held {
            Ok(()) => Verdict::Accepted,
            Err(why) => Verdict::Broken(why),
        }
    }
}

/// One decoder under fuzzing.
pub trait Target {
    /// The decoder's name on the command line and in the report.
    fn name(&self) -> &'static str;
    /// The format of its inputs, which chooses the structure-aware mutations.
    fn format(&self) -> Format;
    /// Valid inputs, made with the library's own encoders and writers.
    fn corpus(&self) -> Vec<Vec<u8>>;
    /// Decodes `input` through the library's real entry point and checks what it accepted.
    fn check(&self, input: &[u8]) -> Verdict;
}

/// Every decoder's name, in the report's order.
pub const NAMES: [&str; 10] =
    ["io", "weights", "command", "model", "settings", "signals", "scenario", "csv", "mcap", "checkpoint"];

/// The decoder named `name`, with its corpus state built; `None` for an unknown name.
pub fn build(name: &str) -> Option<Box<dyn Target>> {
    Some(match name {
        "io" => Box::new(messages::io()),
        "weights" => Box::new(messages::weights()),
        "command" => Box::new(messages::command()),
        "model" => Box::new(messages::model()),
        "settings" => Box::new(settings::Settings::new()),
        "signals" => Box::new(signals::SignalDescription),
        "scenario" => Box::new(scenario::ScenarioFile),
        "csv" => Box::new(csv::CsvLog::new()),
        "mcap" => Box::new(mcap::McapRecording::new()),
        "checkpoint" => Box::new(checkpoint::Checkpoint::new()),
        _ => return None,
    })
}

/// `Err(what)` unless `condition`: one invariant.
pub(crate) fn ensure(condition: bool, what: impl FnOnce() -> String) -> Result<(), String> {
    if condition {
        Ok(())
    } else {
        Err(what())
    }
}

/// Every value finite, or the name of the first that is not.
pub(crate) fn all_finite(field: &str, values: &[f64]) -> Result<(), String> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(format!("{field}[{i}] = {} accepted", values[i])),
    }
}
