//! A scenario file (`lifelong simulate --scenario`, the suite, the simulator service), read as
//! the CLI reads it: TOML into a [`Scenario`], then [`Scenario::validate`]. A scenario that
//! passes must build its plant, and so must every member of a fleet drifting apart from it (the
//! simulator service's `drift_spread`), since both do so with an `expect`.

use super::{ensure, Target, Verdict};
use crate::mutate::Format;
use lifelong::plant::System;
use lifelong::scenario::Scenario;
use std::path::Path;

/// The folders of shipped scenario files (the control and settings folders hold other files).
const FOLDERS: [&str; 4] = ["", "suite", "settle", "after-drift"];

/// The scenario file decoder.
pub struct ScenarioFile;

impl Target for ScenarioFile {
    fn name(&self) -> &'static str {
        "scenario"
    }

    fn format(&self) -> Format {
        Format::Toml
    }

    fn corpus(&self) -> Vec<Vec<u8>> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let mut files: Vec<_> = FOLDERS
            .iter()
            .filter_map(|f| std::fs::read_dir(root.join(f)).ok())
            .flatten()
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        // Sorted, so that the corpus (and so every input of a seed) is the same on every file system.
        files.sort();
        let mut corpus: Vec<Vec<u8>> = files.iter().filter_map(|p| std::fs::read(p).ok()).collect();
        for system in System::ALL {
            let written = toml::to_string(&Scenario::benchmark(system)).expect("a scenario writes as TOML");
            corpus.push(written.into_bytes());
        }
        corpus
    }

    fn check(&self, input: &[u8]) -> Verdict {
        let Ok(text) = std::str::from_utf8(input) else { return Verdict::Refused };
        let Ok(scenario) = toml::from_str::<Scenario>(text) else { return Verdict::Refused };
        match scenario.validate() {
            Err(_) => Verdict::Refused,
            Ok(scenario) => Verdict::from_invariants(invariants(&scenario)),
        }
    }
}

fn invariants(s: &Scenario) -> Result<(), String> {
    let x0 = s.initial_state();
    ensure(x0.len() == s.system.n_states() && x0.iter().all(|v| v.is_finite()), || {
        format!("initial state {x0:?} accepted")
    })?;
    let e = s.excitation();
    let n_u = s.system.signals().n_inputs();
    ensure(e.input_min.len() == n_u && e.input_max.len() == n_u, || "excitation of the wrong length".into())?;
    // Each panics (an `expect` in the library) if validation let a bad drift through.
    s.plant();
    for spread in [0.0, 0.5, 0.99] {
        s.fleet_member(3, spread).plant();
    }
    Ok(())
}
