//! Seeded, structure-aware fuzzing of every decoder of lifelong that takes outside bytes, on a
//! stable toolchain: no sanitizer, no coverage feedback, but valid inputs made by the library
//! itself, mutated with knowledge of their formats, a million at a time, replayable from a seed.
//!
//! # Layout
//! * `targets`: one module per decoder: its corpus, its real entry point, its invariants.
//! * `mutate`: the generator of inputs from a corpus (byte, JSON, TOML, CSV and MCAP mutations).
//! * `run`: one decoder's pass, under `catch_unwind`, timed, findings kept for replay.
//! * `report`: the counts per decoder and their JSON.

#![warn(missing_docs)]

pub mod mutate;
pub mod report;
pub mod run;
pub mod targets;

pub use report::{DecoderReport, Report};
pub use run::Options;
pub use targets::{build, Target, Verdict, NAMES};

/// The seed of a run that names none: CI and the numbers in docs/faults.md use it.
pub const DEFAULT_SEED: u64 = 0x5eed_f022;

/// Runs each decoder of `names` (every one if empty) through `options.inputs` inputs.
///
/// # Errors
/// The first name that is no decoder.
pub fn fuzz(names: &[String], options: &Options) -> Result<Report, String> {
    let names: Vec<&str> =
        if names.is_empty() { NAMES.to_vec() } else { names.iter().map(String::as_str).collect() };
    let mut report = Report { seed: options.seed, ..Report::default() };
    for name in names {
        let target =
            build(name).ok_or_else(|| format!("no decoder '{name}' (decoders: {})", NAMES.join(", ")))?;
        report.decoders.insert(name.to_string(), run::run(target.as_ref(), options));
    }
    Ok(report)
}
