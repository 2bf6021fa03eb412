//! What a run found, per decoder, and its JSON form: `{"seed", "decoders": {NAME: {"inputs",
//! "accepted", "refused", "panics", "violations", "slow", "max_ms", "seconds", ...}}}`.

use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Inputs over this time [ms] count as a hang.
pub const SLOW_MS: f64 = 100.0;

/// One input kept for replay: the first that panicked, broke an invariant, or was slow.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// Index of the input in its decoder's stream (the input replays from the seed and it).
    pub index: u64,
    /// The file the input was written to (replay it with `--replay FILE --decoder NAME`).
    pub file: Option<PathBuf>,
    /// The panic's message and location, the invariant broken, or the time taken.
    pub what: String,
}

/// One decoder's counts.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DecoderReport {
    /// Inputs decoded.
    pub inputs: u64,
    /// Valid inputs the mutations started from.
    pub corpus: usize,
    /// Inputs the decoder accepted.
    pub accepted: u64,
    /// Inputs it refused with an error.
    pub refused: u64,
    /// Inputs on which it panicked.
    pub panics: u64,
    /// Accepted inputs whose result broke an invariant.
    pub violations: u64,
    /// Inputs that took more than [`SLOW_MS`].
    pub slow: u64,
    /// Longest time of one input [ms].
    pub max_ms: f64,
    /// Time of the whole pass, generation included [s].
    pub seconds: f64,
    /// The first input that panicked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_panic: Option<Finding>,
    /// The first accepted input that broke an invariant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_violation: Option<Finding>,
    /// The first input slower than [`SLOW_MS`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_slow: Option<Finding>,
}

impl DecoderReport {
    /// No panic, no violation, no hang.
    pub fn clean(&self) -> bool {
        self.panics == 0 && self.violations == 0 && self.slow == 0
    }
}

/// A whole run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Report {
    /// The seed every input was drawn from.
    pub seed: u64,
    /// Each decoder's counts, by name.
    pub decoders: BTreeMap<String, DecoderReport>,
}

impl Report {
    /// One line per decoder, for the terminal.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<11} {:>9} {:>9} {:>9} {:>6} {:>10} {:>5} {:>9} {:>8}\n",
            "decoder", "inputs", "accepted", "refused", "panics", "violations", "slow", "max_ms", "seconds"
        );
        for (name, d) in &self.decoders {
            out.push_str(&format!(
                "{name:<11} {:>9} {:>9} {:>9} {:>6} {:>10} {:>5} {:>9.3} {:>8.1}\n",
                d.inputs, d.accepted, d.refused, d.panics, d.violations, d.slow, d.max_ms, d.seconds
            ));
        }
        out
    }
}
