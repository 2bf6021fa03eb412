//! A closed-loop scenario file: the plant run (a [`Scenario`]), the controller's section, the
//! setpoint and measured-disturbance schedules and the initial inputs.
//!
//! ```toml
//! name = "reactor2-control"
//! warmup_s = 20.0
//! [plant]                      # a scenario: system, duration, seed, noise, drift
//! system = "reactor2"
//! duration_s = 400.0
//! [initial_input]              # every input, plant units
//! H1 = 25.0
//! [[setpoint]]                 # from t on, the setpoint of each controlled output
//! t = 0.0
//! xA2 = 0.55
//! [[disturbance]]              # from t on, these measured inputs
//! t = 150.0
//! H1 = 27.0
//! [control]                    # the controller: see lifelong::control::ControlConfig
//! ```

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::control::ControlConfig;
use crate::plant::DriftSchedule;
use crate::scenario::Scenario;

/// Values by signal name from time `t` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Schedule {
    /// From this time on (s).
    pub t: f64,
    /// The values, by signal name, plant units.
    #[serde(flatten)]
    pub values: BTreeMap<String, f64>,
}

/// A closed-loop scenario; see the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlScenario {
    /// A name for reports.
    pub name: String,
    /// Samples before this time are not scored (the loop settling from its initial state).
    #[serde(default)]
    pub warmup_s: f64,
    /// The plant run (its excitation is unused: the controller sets the manipulated inputs and
    /// the schedule the others).
    pub plant: Scenario,
    /// Every input at t = 0, plant units.
    pub initial_input: BTreeMap<String, f64>,
    /// Setpoint changes, in time order; the first at t = 0.
    pub setpoint: Vec<Schedule>,
    /// Measured-disturbance changes, in time order.
    #[serde(default)]
    pub disturbance: Vec<Schedule>,
    /// The controller.
    pub control: ControlConfig,
}

/// Why a closed-loop scenario was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlScenarioError {
    /// Not TOML, or fields missing, unknown or mistyped.
    #[error("not a valid closed-loop scenario: {0}")]
    Format(String),
    /// The plant run is invalid.
    #[error("plant: {0}")]
    Plant(String),
    /// A name that is not one of the plant's, or a schedule out of order.
    #[error("{0}")]
    Invalid(String),
}

impl ControlScenario {
    /// Parses and checks a closed-loop scenario.
    ///
    /// # Errors
    /// [`ControlScenarioError`] naming the first problem.
    pub fn from_toml(text: &str) -> Result<Self, ControlScenarioError> {
        let mut s: ControlScenario =
            toml::from_str(text).map_err(|e| ControlScenarioError::Format(e.to_string()))?;
        s.plant = s.plant.validate().map_err(|e| ControlScenarioError::Plant(e.to_string()))?;
        let signals = s.plant.system.signals();
        let inputs: Vec<&str> = signals.inputs.iter().map(|x| x.name.as_str()).collect();
        let controlled: Vec<&str> = s.control.controlled.iter().map(|c| c.name.as_str()).collect();
        let manipulated: Vec<&str> = s.control.manipulated.iter().map(|c| c.name.as_str()).collect();
        let invalid = |m: String| Err(ControlScenarioError::Invalid(m));
        for name in &inputs {
            if !s.initial_input.contains_key(*name) {
                return invalid(format!("initial_input lacks {name}"));
            }
        }
        if let Some(name) = s.initial_input.keys().find(|k| !inputs.contains(&k.as_str())) {
            return invalid(format!("initial_input: no input named {name}"));
        }
        if s.setpoint.first().is_none_or(|p| p.t != 0.0) {
            return invalid("the first setpoint must be at t = 0".into());
        }
        for (what, list, allowed) in
            [("setpoint", &s.setpoint, &controlled), ("disturbance", &s.disturbance, &inputs)]
        {
            if list.windows(2).any(|w| w[0].t.partial_cmp(&w[1].t) != Some(std::cmp::Ordering::Less)) {
                return invalid(format!("{what} times must increase"));
            }
            for entry in list {
                if let Some(name) = entry.values.keys().find(|k| {
                    !allowed.contains(&k.as_str())
                        || (what == "disturbance" && manipulated.contains(&k.as_str()))
                }) {
                    return invalid(format!(
                        "{what} at t = {}: {name} is not a {}",
                        entry.t,
                        if what == "setpoint" { "controlled output" } else { "measured input" }
                    ));
                }
            }
        }
        if let Some(first) = s.setpoint.first() {
            if let Some(name) = controlled.iter().find(|c| !first.values.contains_key(**c)) {
                return invalid(format!("the setpoint at t = 0 lacks {name}"));
            }
        }
        Ok(s)
    }

    /// The time the drift ends (the last breakpoint), scored "after the drift"; the run's end
    /// if it has no drift.
    pub fn drift_end(&self) -> f64 {
        let b = DriftSchedule { drift: self.plant.drift.clone() }.breakpoints();
        b.last().copied().unwrap_or(self.plant.duration_s)
    }

    /// Every input at t = 0, in the order of the plant's signals.
    pub fn initial_inputs(&self) -> Vec<f64> {
        let signals = self.plant.system.signals();
        signals.inputs.iter().map(|s| self.initial_input.get(&s.name).copied().unwrap_or(f64::NAN)).collect()
    }

    /// Every input in force at `t` by the disturbance schedule, in the order of the plant's
    /// signals (the manipulated ones at their initial values).
    pub fn inputs_at(&self, t: f64) -> Vec<f64> {
        let signals = self.plant.system.signals();
        let names: Vec<&str> = signals.inputs.iter().map(|s| s.name.as_str()).collect();
        at(&self.disturbance, t, &names, &self.initial_inputs())
    }

    /// The setpoint of each controlled output (in the control section's order) at `t`.
    pub fn setpoint_at(&self, t: f64) -> Vec<f64> {
        let names: Vec<&str> = self.control.controlled.iter().map(|c| c.name.as_str()).collect();
        let initial: Vec<f64> =
            names.iter().map(|n| self.setpoint[0].values.get(*n).copied().unwrap_or(f64::NAN)).collect();
        at(&self.setpoint, t, &names, &initial)
    }

    /// The time the drift starts; the run's end if it has none.
    pub fn drift_start(&self) -> f64 {
        let b = DriftSchedule { drift: self.plant.drift.clone() }.breakpoints();
        b.first().copied().unwrap_or(self.plant.duration_s)
    }
}

/// The values of `schedule` in force at `t` for `names`, starting from `initial`.
pub(crate) fn at(schedule: &[Schedule], t: f64, names: &[&str], initial: &[f64]) -> Vec<f64> {
    let mut v = initial.to_vec();
    for entry in schedule.iter().take_while(|e| e.t <= t + 1e-9) {
        for (i, name) in names.iter().enumerate() {
            if let Some(x) = entry.values.get(*name) {
                v[i] = *x;
            }
        }
    }
    v
}
