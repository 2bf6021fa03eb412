//! Scenarios: a plant run described in one TOML file (plant parameters, initial state, drift,
//! measurement noise, excitation, duration and seed), so that a simulator, a test and a
//! benchmark all run the same experiment from the same file.
//!
//! ```toml
//! name = "paper"
//! system = "reactor2"     # or "quadtank"; default reactor2
//! duration_s = 300.0
//! seed = 7
//! [parameters]            # overrides of the plant's nominal parameters, optional
//! kB = 0.089
//! [noise]                 # measurement noise standard deviation, physical units, optional
//! T2 = 0.05
//! [[drift]]
//! parameter = "kA"
//! shape = "ramp"
//! t_start = 100.0
//! t_end = 200.0
//! to = 0.326
//! ```

use crate::data::Excitation;
use crate::plant::{
    Change, DriftError, DriftSchedule, NamedParameters, PlantParameters, Shape, SimulatedPlant, System,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A whole plant run, as written in a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A name for logs and reports.
    #[serde(default = "default_name")]
    pub name: String,
    /// The simulated plant: "reactor2" (the default) or "quadtank".
    #[serde(default)]
    pub system: System,
    /// Simulated duration (s).
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Seed of the excitation and of the noise.
    #[serde(default)]
    pub seed: u64,
    /// Plant parameters that differ from their nominal values, by the plant's names.
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// State at t = 0; default the plant's (reactor 2: [35, 0.55, 0.38, 400]; quadruple tank:
    /// [12.4, 12.7, 1.8, 1.4]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_state: Option<Vec<f64>>,
    /// Standard deviation of the measurement noise by output name, physical units; an output
    /// not named has none.
    #[serde(default)]
    pub noise: BTreeMap<String, f64>,
    /// The excitation protocol of the inputs; default the plant's benchmark protocol.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<Excitation>,
    /// Parameter changes over time.
    #[serde(default)]
    pub drift: Vec<Change>,
    /// When an adapter scored on this scenario updates: t in [from, until) seconds. Absent:
    /// over the drift (see [`Scenario::adaptation_interval`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adapt_between_s: Option<[f64; 2]>,
    /// When the drift counts as over, for the score at the drift's end (s): at or after the
    /// last change's end, at most the run's end. Absent: the end of the span updates run over
    /// by default (see [`Scenario::drift_end`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift_end_s: Option<f64>,
}

fn default_name() -> String {
    "unnamed".into()
}

fn default_duration() -> f64 {
    300.0
}

/// Why a scenario was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The drift schedule is inconsistent.
    #[error("drift: {0}")]
    Drift(#[from] DriftError),
    /// A number is out of its domain.
    #[error("{0}")]
    Invalid(String),
}

impl Scenario {
    /// The paper's experiment: 300 s, kA 0.336 -> 0.326 over [100, 200] s, no noise.
    pub fn paper() -> Self {
        Self {
            name: "paper".into(),
            system: System::Reactor2,
            duration_s: 300.0,
            seed: 7,
            parameters: BTreeMap::new(),
            initial_state: None,
            noise: BTreeMap::new(),
            excitation: None,
            drift: DriftSchedule::paper().drift,
            adapt_between_s: None,
            drift_end_s: None,
        }
    }

    /// A plant's benchmark run: the paper's for reactor 2; for the quadruple tank 3000 s with
    /// k1 3.33 → 2.83 over [1000, 2000] s (`scenarios/quadtank-drift.toml`), no noise.
    pub fn benchmark(system: System) -> Self {
        match system {
            System::Reactor2 => Self::paper(),
            System::Quadtank => Self {
                name: "quadtank-drift".into(),
                system,
                duration_s: 3000.0,
                drift: system.benchmark_drift().drift,
                ..Self::paper()
            },
        }
    }

    /// The state at t = 0.
    pub fn initial_state(&self) -> Vec<f64> {
        self.initial_state.clone().unwrap_or_else(|| self.system.default_initial_state())
    }

    /// The excitation protocol.
    pub fn excitation(&self) -> Excitation {
        self.excitation.clone().unwrap_or_else(|| Excitation::benchmark(self.system))
    }

    /// The noise's standard deviation of every output, in the plant's output order.
    pub fn noise_sigma(&self) -> Vec<f64> {
        let signals = self.system.signals();
        signals.output_names().iter().map(|n| self.noise.get(*n).copied().unwrap_or(0.0)).collect()
    }

    /// True when no output is noisy.
    pub fn is_noise_free(&self) -> bool {
        self.noise.values().all(|&s| s == 0.0)
    }

    /// Checks every field; call once after reading a file.
    pub fn validate(self) -> Result<Self, ScenarioError> {
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(ScenarioError::Invalid(format!(
                "duration_s must be positive, got {}",
                self.duration_s
            )));
        }
        let system = self.system;
        let invalid = |message: String| Err(ScenarioError::Invalid(message));
        system
            .check_names(self.parameters.keys().map(String::as_str))
            .map_err(|e| ScenarioError::Invalid(e.to_string()))?;
        system
            .check_names(self.drift.iter().map(|c| c.parameter.as_str()))
            .map_err(|e| ScenarioError::Invalid(format!("drift: {e}")))?;
        if let Some((name, v)) = self.parameters.iter().find(|(_, v)| !v.is_finite()) {
            return invalid(format!("parameter {name} must be finite, got {v}"));
        }
        let x0 = self.initial_state();
        if x0.len() != system.n_states() || x0.iter().any(|v| !v.is_finite()) || x0[0] <= 0.0 {
            return invalid(format!(
                "initial_state must be {} finite values, the first above 0 ({system})",
                system.n_states()
            ));
        }
        let outputs = system.signals();
        if let Some(name) = self.noise.keys().find(|n| !outputs.output_names().contains(&n.as_str())) {
            return invalid(format!(
                "noise: {system} has no output '{name}' (it has: {})",
                outputs.output_names().join(", ")
            ));
        }
        if self.noise.values().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return invalid("noise levels must be finite and >= 0".into());
        }
        let e = &self.excitation();
        if e.input_min.len() != outputs.n_inputs() || e.input_max.len() != outputs.n_inputs() {
            return invalid(format!("excitation needs {} input ranges ({system})", outputs.n_inputs()));
        }
        if e.hold_min == 0
            || e.hold_max < e.hold_min
            || e.input_min
                .iter()
                .zip(&e.input_max)
                .any(|(lo, hi)| !(lo.is_finite() && hi.is_finite() && lo <= hi))
        {
            return Err(ScenarioError::Invalid(
                "excitation needs 1 <= hold_min <= hold_max and input_min <= input_max".into(),
            ));
        }
        let schedule = DriftSchedule { drift: self.drift.clone() };
        let last_change = schedule.breakpoints().last().copied().unwrap_or(0.0);
        schedule.validate()?;
        if let Some([from, until]) = self.adapt_between_s {
            if !(from.is_finite() && from >= 0.0 && from < until) {
                return Err(ScenarioError::Invalid(format!(
                    "adapt_between_s needs 0 <= from < until, got [{from}, {until}]"
                )));
            }
        }
        if let Some(end) = self.drift_end_s {
            // After the last change the plant is the run's end's, which the drift's end is
            // scored against.
            let last = last_change;
            if !(end.is_finite() && end >= last && end <= self.duration_s) {
                return invalid(format!(
                    "drift_end_s needs the last change's end ({last}) <= drift_end_s <= duration_s ({}), got {end}",
                    self.duration_s
                ));
            }
        }
        Ok(self)
    }

    /// When an adapter scored on this scenario updates, [from, until) in seconds: the file's
    /// `adapt_between_s`, else the drift's span (from the first change's start to the last
    /// one's end, as the paper adapts during its ramp), running on to the end of the run when
    /// that span is empty (a drift of steps only), and the whole run without a drift.
    pub fn adaptation_interval(&self) -> [f64; 2] {
        self.adapt_between_s.unwrap_or_else(|| self.drift_interval())
    }

    /// When the drift counts as over (s), the time the score at the drift's end is taken: the
    /// file's `drift_end_s`, else the end of the span updates run over by default (the last
    /// change's end; for a drift of steps at one time, and without a drift, the run's end; a
    /// run cut before its drift ends is scored at its end), whatever the file's
    /// `adapt_between_s`. A suite scenario, whose updates stop there, is
    /// scored at its drift's end and its run's end alike; one whose updates go on is not.
    pub fn drift_end(&self) -> f64 {
        self.drift_end_s.unwrap_or_else(|| self.drift_interval()[1].min(self.duration_s))
    }

    /// The span updates run over by default: the drift's, as the paper adapts during its ramp.
    fn drift_interval(&self) -> [f64; 2] {
        let breakpoints = DriftSchedule { drift: self.drift.clone() }.breakpoints();
        match (breakpoints.first(), breakpoints.last()) {
            (Some(&from), Some(&until)) if until > from => [from, until],
            (Some(&from), _) => [from, self.duration_s],
            _ => [0.0, self.duration_s],
        }
    }

    /// The plant's parameters at the end of the run, which the after-drift error is scored on.
    pub fn final_parameters(&self) -> PlantParameters {
        self.plant().parameters_at(self.duration_s)
    }

    /// The plant's parameters before any drift.
    pub fn base_parameters(&self) -> PlantParameters {
        let mut base = self.system.nominal();
        for (name, &value) in &self.parameters {
            base.set_named(name, value);
        }
        base
    }

    /// The plant this scenario runs.
    ///
    /// # Panics
    /// On a drift of a parameter the plant lacks, which [`Scenario::validate`] refuses.
    pub fn plant(&self) -> SimulatedPlant {
        let drift = DriftSchedule { drift: self.drift.clone() };
        self.system
            .plant(self.base_parameters(), drift)
            .expect("a validated scenario drifts its plant's parameters")
    }

    /// Plant `index` of a simulated fleet: the same scenario with seed `seed + index` (so plant
    /// 0 is this scenario itself), and, when `drift_spread` > 0, every drift change's size
    /// scaled by a factor drawn uniformly in [1 − spread, 1 + spread] from that seed, so the
    /// plants drift apart.
    pub fn fleet_member(&self, index: u64, drift_spread: f64) -> Self {
        let mut member = self.clone();
        member.seed = self.seed.wrapping_add(index);
        if drift_spread > 0.0 {
            let mut rng = crate::rng::Rng::for_stream(member.seed, &[2]);
            let factor = rng.uniform_in(1.0 - drift_spread, 1.0 + drift_spread);
            let base = self.base_parameters();
            for change in &mut member.drift {
                let origin_of = base.get_named(&change.parameter).unwrap_or(f64::NAN);
                let from_base = |to: f64, from: Option<f64>| {
                    let origin = from.unwrap_or(origin_of);
                    origin + (to - origin) * factor
                };
                change.shape = match change.shape {
                    Shape::Ramp { t_start, t_end, from, to } => {
                        Shape::Ramp { t_start, t_end, from, to: from_base(to, from) }
                    }
                    Shape::Step { t, to } => Shape::Step { t, to: from_base(to, None) },
                };
            }
        }
        member
    }

    /// Number of samples in `duration_s`.
    pub fn samples(&self) -> usize {
        (self.duration_s * (1.0 / self.system.signals().tau)).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_paper_scenario_is_the_paper() {
        let text = include_str!("../scenarios/paper.toml");
        let s: Scenario = toml::from_str(text).unwrap();
        assert_eq!(s.validate().unwrap(), Scenario::paper());
    }

    #[test]
    fn overrides_and_bad_values() {
        let s: Scenario =
            toml::from_str("duration_s = 10\n[parameters]\nkB = 0.1\n[noise]\nT2 = 0.5\n").unwrap();
        let s = s.validate().unwrap();
        assert_eq!(s.base_parameters().get_named("kB"), Some(0.1));
        assert_eq!(s.samples(), 100);
        assert_eq!(s.noise_sigma(), [0.0, 0.0, 0.0, 0.5]);
        let unknown: Scenario = toml::from_str("[parameters]\nkZ = 1\n").unwrap();
        assert!(unknown.validate().unwrap_err().to_string().contains("kZ"));
        let noisy: Scenario = toml::from_str("[noise]\nh1 = 1\n").unwrap();
        assert!(noisy.validate().unwrap_err().to_string().contains("h1"));
        assert!(toml::from_str::<Scenario>("speed = 1\n").is_err());
        let neg: Scenario = toml::from_str("duration_s = -1\n").unwrap();
        assert!(neg.validate().is_err());
        let backwards: Scenario = toml::from_str("adapt_between_s = [200.0, 100.0]\n").unwrap();
        assert!(backwards.validate().is_err());
    }

    #[test]
    fn updates_run_over_the_drift_unless_told_otherwise() {
        let paper = Scenario::paper();
        assert_eq!(paper.adaptation_interval(), [100.0, 200.0]);
        assert_eq!(paper.final_parameters().get_named("kA"), Some(0.326));
        let step = "[[drift]]\nparameter = \"kB\"\nshape = \"step\"\nt = 150.0\nto = 0.1\n";
        let step: Scenario = toml::from_str(step).unwrap();
        assert_eq!(step.adaptation_interval(), [150.0, 300.0]);
        let still: Scenario = toml::from_str("duration_s = 400\n").unwrap();
        assert_eq!(still.adaptation_interval(), [0.0, 400.0]);
        let told: Scenario = toml::from_str("adapt_between_s = [100.0, 400.0]\n").unwrap();
        assert_eq!(told.validate().unwrap().adaptation_interval(), [100.0, 400.0]);
    }

    #[test]
    fn every_shipped_scenario_reads_and_the_after_drift_pairs_differ_only_in_when_updates_run() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
        let read = |path: &std::path::Path| -> Scenario {
            let text = std::fs::read_to_string(path).unwrap();
            let scenario: Scenario =
                toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            scenario.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        };
        let files = |dir: &str| {
            let mut files: Vec<_> =
                std::fs::read_dir(root.join(dir)).unwrap().map(|e| e.unwrap().path()).collect();
            files.sort();
            files
        };
        let suite = files("suite");
        assert!(suite.len() >= 16, "{} suite files", suite.len());
        suite.iter().for_each(|f| drop(read(f)));
        let after = files("after-drift");
        assert_eq!(after.len(), 4);
        for pair in after.chunks(2) {
            let (over_the_drift, all_along) = (read(&pair[0]), read(&pair[1]));
            assert_eq!(over_the_drift.adaptation_interval(), [100.0, 200.0]);
            assert_eq!(all_along.adaptation_interval(), [100.0, 600.0]);
            let renamed = Scenario {
                name: over_the_drift.name.clone(),
                adapt_between_s: over_the_drift.adapt_between_s,
                ..all_along
            };
            assert_eq!(renamed, over_the_drift);
        }
    }

    #[test]
    fn every_settle_drift_is_a_suite_drift_adapted_on_to_the_run_s_end_and_scored_where_the_suite_ends() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
        let read_dir = |dir: &str| -> Vec<Scenario> {
            let mut files: Vec<_> =
                std::fs::read_dir(root.join(dir)).unwrap().map(|e| e.unwrap().path()).collect();
            files.sort();
            files
                .iter()
                .map(|path| {
                    let text = std::fs::read_to_string(path).unwrap();
                    let scenario: Scenario =
                        toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                    scenario.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display()))
                })
                .collect()
        };
        let (suite, settle) = (read_dir("suite"), read_dir("settle"));
        assert_eq!(settle.len(), 13);
        for s in &settle {
            let more = match s.system {
                System::Reactor2 => 300.0,
                System::Quadtank => 2000.0,
            };
            // Updates run to the run's end, with the suite's 0.1 % noise.
            assert_eq!(s.adaptation_interval()[1], s.duration_s, "{}", s.name);
            let noisy = suite.iter().find(|t| t.system == s.system && t.name.contains("noise-0.1")).unwrap();
            assert_eq!(s.noise, noisy.noise, "{}", s.name);
            // The suite's file of the same drift (and, without one, its still plant) is the run
            // cut `more` seconds earlier; its updates stop where the settle run scores its
            // drift's end, which is the suite file's drift's end too.
            let twin = suite
                .iter()
                .find(|t| t.system == s.system && t.drift == s.drift && t.duration_s + more == s.duration_s)
                .unwrap_or_else(|| panic!("{}: no suite file of its drift", s.name));
            assert_eq!(s.adaptation_interval()[0], twin.adaptation_interval()[0], "{}", s.name);
            if !s.drift.is_empty() {
                let suite_end = twin.adaptation_interval()[1];
                assert_eq!((s.drift_end(), twin.drift_end()), (suite_end, suite_end), "{}", s.name);
            }
        }
    }

    #[test]
    fn a_drift_end_before_the_last_change_or_after_the_run_is_refused() {
        let step =
            "duration_s = 600.0\n[[drift]]\nparameter = \"kA\"\nshape = \"step\"\nt = 150.0\nto = 0.326\n";
        let with = |end: f64| toml::from_str::<Scenario>(&format!("drift_end_s = {end:?}\n{step}")).unwrap();
        assert_eq!(toml::from_str::<Scenario>(step).unwrap().drift_end(), 600.0);
        assert_eq!(with(300.0).validate().unwrap().drift_end(), 300.0);
        assert!(with(100.0).validate().unwrap_err().to_string().contains("drift_end_s"));
        assert!(with(700.0).validate().is_err());
        assert!(Scenario { drift_end_s: Some(f64::NAN), ..with(300.0) }.validate().is_err());
    }

    #[test]
    fn the_shipped_quadtank_drift_is_pump_1_wearing() {
        let text = include_str!("../scenarios/quadtank-drift.toml");
        let s: Scenario = toml::from_str::<Scenario>(text).unwrap().validate().unwrap();
        assert_eq!((s.system, s.samples()), (System::Quadtank, 1500));
        assert_eq!(s.final_parameters(), System::Quadtank.drifted());
        assert_eq!(s, Scenario::benchmark(System::Quadtank));
        assert_eq!(s.adaptation_interval(), [1000.0, 2000.0]);
        let reactor_drift: Scenario = toml::from_str(&text.replace("k1", "kA")).unwrap();
        assert!(reactor_drift.validate().is_err());
    }
}
