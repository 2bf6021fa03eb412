//! A plant's signal description (`--signals FILE.toml` of the CSV import and the trainer), read
//! by [`Signals::from_toml`]. One that passes names at least one input and one output, all
//! distinct and fit for a CSV header, with a finite positive τ and finite ranges in order.

use super::{ensure, Target, Verdict};
use crate::mutate::Format;
use lifelong::plant::System;
use lifelong::signals::Signals;

/// The signal description decoder.
pub struct SignalDescription;

impl Target for SignalDescription {
    fn name(&self) -> &'static str {
        "signals"
    }

    fn format(&self) -> Format {
        Format::Toml
    }

    fn corpus(&self) -> Vec<Vec<u8>> {
        let mut corpus: Vec<Vec<u8>> = System::ALL
            .iter()
            .map(|s| toml::to_string(&s.signals()).expect("signals write as TOML").into_bytes())
            .collect();
        corpus.push(include_bytes!("../../../examples/python/plant.toml").to_vec());
        let timed = Signals { time_column: Some("time_s".into()), ..Signals::reactor2() };
        corpus.push(toml::to_string(&timed).expect("signals write as TOML").into_bytes());
        corpus
    }

    fn check(&self, input: &[u8]) -> Verdict {
        let Ok(text) = std::str::from_utf8(input) else { return Verdict::Refused };
        match Signals::from_toml(text) {
            Err(_) => Verdict::Refused,
            Ok(signals) => Verdict::from_invariants(invariants(&signals)),
        }
    }
}

fn invariants(s: &Signals) -> Result<(), String> {
    ensure(s.tau.is_finite() && s.tau > 0.0, || format!("tau = {} accepted", s.tau))?;
    ensure(s.n_inputs() > 0 && s.n_outputs() > 0, || "no input or no output accepted".into())?;
    let mut names: Vec<&str> = s.input_names().into_iter().chain(s.output_names()).collect();
    names.push(s.time_column());
    let count = names.len();
    names.sort_unstable();
    names.dedup();
    ensure(names.len() == count, || "a name used twice accepted".into())?;
    for signal in s.inputs.iter().chain(&s.outputs) {
        let name = signal.name.as_str();
        ensure(!name.is_empty() && name.trim() == name && !name.contains(','), || {
            format!("a name {name:?} no CSV header can hold accepted")
        })?;
        if let Some((lo, hi)) = signal.range() {
            ensure(lo.is_finite() && hi.is_finite() && lo < hi, || {
                format!("range [{lo}, {hi}] of {} accepted", signal.name)
            })?;
        }
    }
    Ok(())
}
