//! Scenarios: a plant run described in one TOML file (plant parameters, initial state, drift,
//! measurement noise, excitation, duration and seed), so that a simulator, a test and a
//! benchmark all run the same experiment from the same file.
//!
//! ```toml
//! name = "paper"
//! duration_s = 300.0
//! seed = 7
//! [parameters]            # overrides of Table I, optional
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
    Change, DriftError, DriftSchedule, ParameterName, Parameters, Plant, Shape, State, DEFAULT_INITIAL_STATE,
    N_OUTPUTS,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Standard deviation of the measurement noise of each output, physical units; absent = 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NoiseLevels {
    /// Level of reactor 2.
    #[serde(rename = "H2", default)]
    pub h2: f64,
    /// Mass fraction of A.
    #[serde(rename = "xA2", default)]
    pub xa2: f64,
    /// Mass fraction of B.
    #[serde(rename = "xB2", default)]
    pub xb2: f64,
    /// Temperature.
    #[serde(rename = "T2", default)]
    pub t2: f64,
}

impl NoiseLevels {
    /// The levels in output order.
    pub fn as_array(&self) -> [f64; N_OUTPUTS] {
        [self.h2, self.xa2, self.xb2, self.t2]
    }

    /// From levels in output order.
    pub fn from_array(a: [f64; N_OUTPUTS]) -> Self {
        Self { h2: a[0], xa2: a[1], xb2: a[2], t2: a[3] }
    }

    /// True when every level is zero.
    pub fn is_zero(&self) -> bool {
        self.as_array().iter().all(|&s| s == 0.0)
    }
}

/// A whole plant run, as written in a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A name for logs and reports.
    #[serde(default = "default_name")]
    pub name: String,
    /// Simulated duration [s].
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Seed of the excitation and of the noise.
    #[serde(default)]
    pub seed: u64,
    /// Table I parameters that differ from their nominal values.
    #[serde(default)]
    pub parameters: BTreeMap<ParameterName, f64>,
    /// State at t = 0, [H2, xA2, xB2, T2]; default [35, 0.55, 0.38, 400].
    #[serde(default = "default_initial_state")]
    pub initial_state: State,
    /// Measurement noise.
    #[serde(default)]
    pub noise: NoiseLevels,
    /// The excitation protocol of the inputs; default the paper's.
    #[serde(default)]
    pub excitation: Excitation,
    /// Parameter changes over time.
    #[serde(default)]
    pub drift: Vec<Change>,
    /// When an adapter scored on this scenario updates: t in [from, until) seconds. Absent:
    /// over the drift (see [`Scenario::adaptation_interval`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adapt_between_s: Option<[f64; 2]>,
}

fn default_name() -> String {
    "unnamed".into()
}

fn default_duration() -> f64 {
    300.0
}

fn default_initial_state() -> State {
    DEFAULT_INITIAL_STATE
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
            duration_s: 300.0,
            seed: 7,
            parameters: BTreeMap::new(),
            initial_state: DEFAULT_INITIAL_STATE,
            noise: NoiseLevels::default(),
            excitation: Excitation::paper(),
            drift: DriftSchedule::paper().drift,
            adapt_between_s: None,
        }
    }

    /// Checks every field; call once after reading a file.
    pub fn validate(self) -> Result<Self, ScenarioError> {
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(ScenarioError::Invalid(format!(
                "duration_s must be positive, got {}",
                self.duration_s
            )));
        }
        if let Some((name, v)) = self.parameters.iter().find(|(_, v)| !v.is_finite()) {
            return Err(ScenarioError::Invalid(format!("parameter {name} must be finite, got {v}")));
        }
        if self.initial_state.iter().any(|v| !v.is_finite()) || self.initial_state[0] <= 0.0 {
            return Err(ScenarioError::Invalid("initial_state must be finite with H2 > 0".into()));
        }
        if self.noise.as_array().iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(ScenarioError::Invalid("noise levels must be finite and >= 0".into()));
        }
        let e = &self.excitation;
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
        DriftSchedule { drift: self.drift.clone() }.validate()?;
        if let Some([from, until]) = self.adapt_between_s {
            if !(from.is_finite() && from >= 0.0 && from < until) {
                return Err(ScenarioError::Invalid(format!(
                    "adapt_between_s needs 0 <= from < until, got [{from}, {until}]"
                )));
            }
        }
        Ok(self)
    }

    /// When an adapter scored on this scenario updates, [from, until) in seconds: the file's
    /// `adapt_between_s`, else the drift's span (from the first change's start to the last
    /// one's end, as the paper adapts during its ramp), running on to the end of the run when
    /// that span is empty (a drift of steps only), and the whole run without a drift.
    pub fn adaptation_interval(&self) -> [f64; 2] {
        if let Some(interval) = self.adapt_between_s {
            return interval;
        }
        let breakpoints = DriftSchedule { drift: self.drift.clone() }.breakpoints();
        match (breakpoints.first(), breakpoints.last()) {
            (Some(&from), Some(&until)) if until > from => [from, until],
            (Some(&from), _) => [from, self.duration_s],
            _ => [0.0, self.duration_s],
        }
    }

    /// The plant's parameters at the end of the run, which the after-drift error is scored on.
    pub fn final_parameters(&self) -> Parameters {
        self.plant().parameters_at(self.duration_s)
    }

    /// The plant this scenario runs.
    pub fn plant(&self) -> Plant {
        let mut base = Parameters::NOMINAL;
        for (&name, &value) in &self.parameters {
            base.set(name, value);
        }
        Plant { base, drift: DriftSchedule { drift: self.drift.clone() } }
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
            let base = self.plant().base;
            for change in &mut member.drift {
                let parameter = change.parameter;
                let from_base = |to: f64, from: Option<f64>| {
                    let origin = from.unwrap_or_else(|| base.get(parameter));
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
        (self.duration_s * f64::from(crate::plant::SAMPLES_PER_SECOND)).round() as usize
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
        assert_eq!(s.plant().base.kb, 0.1);
        assert_eq!(s.samples(), 100);
        assert_eq!(s.noise.as_array(), [0.0, 0.0, 0.0, 0.5]);
        assert!(toml::from_str::<Scenario>("[parameters]\nkZ = 1\n").is_err());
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
        assert_eq!(paper.final_parameters().ka, 0.326);
        let step = "[[drift]]\nparameter = \"kB\"\nshape = \"step\"\nt = 150.0\nto = 0.1\n";
        let step: Scenario = toml::from_str(step).unwrap();
        assert_eq!(step.adaptation_interval(), [150.0, 300.0]);
        let still: Scenario = toml::from_str("duration_s = 400\n").unwrap();
        assert_eq!(still.adaptation_interval(), [0.0, 400.0]);
        let told: Scenario = toml::from_str("adapt_between_s = [100.0, 400.0]\n").unwrap();
        assert_eq!(told.validate().unwrap().adaptation_interval(), [100.0, 400.0]);
    }
}
