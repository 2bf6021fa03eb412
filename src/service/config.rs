//! The services' TOML configuration files. Each binary reads one (`--config FILE.toml`), then
//! applies its flags on top, then validates the result once at startup.

use crate::adaptation::AdapterConfig;
use crate::topics::{fleet_member, PlantId, PlantPattern, Service};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Why a configuration was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// Not TOML, or unknown or mistyped fields.
    #[error("{0}")]
    Format(String),
    /// A value out of its domain.
    #[error("{0}")]
    Invalid(String),
    /// A `FROM:UNTIL` interval of seconds with a part that is not what it must be.
    #[error("'{part}' is not {expected}")]
    Interval {
        /// The part at fault: the whole text, or the side that is not a number.
        part: String,
        /// What the part must be: `FROM:UNTIL` or `a number`.
        expected: &'static str,
    },
}

/// `lifelong-adapter`'s file (schema: `schemas/adapter-service.schema.json`).
///
/// ```toml
/// plant = "reactor2"
/// model = "models/lstm.json"
/// checkpoint_dir = "state"
/// [adapter]
/// horizon = 10
/// mu = 0.1
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct AdapterServiceConfig {
    /// Plant id of the keys, when the adapter serves one plant.
    pub plant: String,
    /// The plants to serve, as a pattern in which `*` stands for any characters
    /// (`reactor2-*`); overrides `plant`. A plant gets its adapter state at its first sample
    /// (or when its simulator's liveliness token appears).
    pub plants: Option<String>,
    /// The adapter's name: the key of its fleet status, `lifelong/<name>/fleet`.
    pub name: String,
    /// Worker threads solving windows; 0: one per core.
    pub workers: usize,
    /// Samples waiting per plant before the adapter holds back the publisher. The default, 256,
    /// is 25 s of a plant at 10 Hz and four of a worker's turns; a larger inbox only holds more
    /// memory while a fast replay floods the adapter.
    pub backlog: usize,
    /// The model file to start from.
    pub model: PathBuf,
    /// Directory of the checkpoints, one per plant; none: no checkpoint, no resume.
    pub checkpoint_dir: Option<PathBuf>,
    /// Flush every checkpoint to the disk (fsync) before the update it holds is published, so
    /// it survives a power loss; false: it survives the adapter being killed, not a power
    /// loss, and costs far less (what a fleet of hundreds of plants wants).
    pub checkpoint_fsync: bool,
    /// Period of the metrics (s).
    pub metrics_interval_s: f64,
    /// Shortest interval between two log lines about the same kind of bad sample (s).
    pub log_interval_s: f64,
    /// The moving-horizon adapter's settings.
    pub adapter: AdapterConfig,
}

impl Default for AdapterServiceConfig {
    fn default() -> Self {
        Self {
            plant: crate::topics::DEFAULT_PLANT.into(),
            plants: None,
            name: "adapter".into(),
            workers: 0,
            backlog: 256,
            model: PathBuf::from("models/lstm.json"),
            checkpoint_dir: None,
            checkpoint_fsync: true,
            metrics_interval_s: 1.0,
            log_interval_s: 10.0,
            adapter: AdapterConfig::default(),
        }
    }
}

impl AdapterServiceConfig {
    /// Reads a file's text.
    ///
    /// # Errors
    /// [`ConfigError::Format`] with the line and column.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Format(e.to_string()))
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the field.
    pub fn validate(self) -> Result<Self, ConfigError> {
        self.pattern()?;
        PlantId::new(&self.name).map_err(|e| ConfigError::Invalid(format!("name: {e}")))?;
        if self.backlog == 0 {
            return Err(ConfigError::Invalid("backlog must be at least 1".into()));
        }
        positive("metrics_interval_s", self.metrics_interval_s)?;
        positive("log_interval_s", self.log_interval_s)?;
        self.adapter.validate().map_err(|e| ConfigError::Invalid(format!("adapter: {e}")))?;
        Ok(self)
    }
}

impl AdapterServiceConfig {
    /// The plants served: `plants` if given, else the one `plant`.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] for an invalid id or pattern.
    pub fn pattern(&self) -> Result<PlantPattern, ConfigError> {
        match &self.plants {
            Some(p) => PlantPattern::new(p).map_err(|e| ConfigError::Invalid(e.to_string())),
            None => {
                PlantId::new(&self.plant).map_err(|e| ConfigError::Invalid(e.to_string())).and_then(|id| {
                    PlantPattern::new(id.as_str()).map_err(|e| ConfigError::Invalid(e.to_string()))
                })
            }
        }
    }

    /// Worker threads: `workers`, or one per core.
    pub fn worker_count(&self) -> usize {
        if self.workers > 0 {
            self.workers
        } else {
            std::thread::available_parallelism().map_or(2, |n| n.get())
        }
    }
}

/// `lifelong-sim`'s file (schema: `schemas/sim-service.schema.json`).
///
/// ```toml
/// plant = "reactor2"
/// scenario = "scenarios/paper.toml"
/// speed = 10.0
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Plant id of the keys; with `plants`, the prefix of the fleet's ids.
    pub plant: String,
    /// Simulate a fleet of this many plants, `<plant>-0000` ..., plant i with seed
    /// `seed + i`; none: one plant, `plant`.
    pub plants: Option<usize>,
    /// With `plants`: each plant's drift scaled by a factor drawn in [1 − spread, 1 + spread].
    pub drift_spread: f64,
    /// Scenario file; none: the paper's drift scenario.
    pub scenario: Option<PathBuf>,
    /// Simulated seconds per wall-clock second: 1 is real time, 0 as fast as the subscribers
    /// take the samples.
    pub speed: f64,
    /// Simulated duration (s); none: the scenario's.
    pub duration_s: Option<f64>,
    /// Publish from this plant time on (s): the run before it is simulated but not sent, so a
    /// run can continue where an earlier one stopped (seq continues too).
    pub start_s: f64,
    /// Publish the truth every this many samples.
    pub truth_every: u64,
    /// Services whose liveliness tokens must be seen before the first sample (sim, adapter,
    /// recorder, replay).
    pub wait_for: Vec<String>,
    /// Longest wait for them (s); past it the simulator fails.
    pub wait_timeout_s: f64,
    /// Where the manipulated inputs come from: `scenario` (the scenario's excitation, open
    /// loop) or `external` (the controller's `command` topic, closed loop; the scenario file
    /// is then a closed-loop scenario, `scenarios/control/<system>.toml` by default).
    pub control: ControlSource,
    /// With `control = "external"`: how long after publishing a sample the simulator waits at
    /// most for the command answering it (s) (paced, it also waits until the next sample is
    /// due); past it, it holds the last command and counts the sample missing.
    pub command_timeout_s: f64,
    /// With `control = "external"`: period of the loop metrics on `sim/metrics` (s).
    pub metrics_interval_s: f64,
}

/// Where the simulator's manipulated inputs come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ControlSource {
    /// The scenario's excitation, open loop.
    #[default]
    Scenario,
    /// The `command` topic, closed loop.
    External,
}

impl std::str::FromStr for ControlSource {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "scenario" => Ok(Self::Scenario),
            "external" => Ok(Self::External),
            _ => Err(format!("unknown control source '{s}' (known: scenario, external)")),
        }
    }
}

impl std::fmt::Display for ControlSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Scenario => "scenario",
            Self::External => "external",
        })
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            plant: crate::topics::DEFAULT_PLANT.into(),
            plants: None,
            drift_spread: 0.0,
            scenario: None,
            speed: 1.0,
            duration_s: None,
            start_s: 0.0,
            truth_every: 1,
            wait_for: Vec::new(),
            wait_timeout_s: 30.0,
            control: ControlSource::Scenario,
            command_timeout_s: 1.0,
            metrics_interval_s: 0.5,
        }
    }
}

impl SimConfig {
    /// Reads a file's text.
    ///
    /// # Errors
    /// [`ConfigError::Format`] with the line and column.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Format(e.to_string()))
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the field.
    pub fn validate(self) -> Result<Self, ConfigError> {
        PlantId::new(&self.plant).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        if self.plants.is_some_and(|m| !(1..=100_000).contains(&m)) {
            return Err(ConfigError::Invalid("plants must be in 1..=100000".into()));
        }
        if !(self.drift_spread.is_finite() && (0.0..1.0).contains(&self.drift_spread)) {
            return Err(ConfigError::Invalid(format!(
                "drift_spread must be in [0, 1), got {}",
                self.drift_spread
            )));
        }
        if !(self.speed.is_finite() && self.speed >= 0.0) {
            return Err(ConfigError::Invalid(format!("speed must be finite and >= 0, got {}", self.speed)));
        }
        if let Some(d) = self.duration_s {
            positive("duration_s", d)?;
        }
        if !(self.start_s.is_finite() && self.start_s >= 0.0) {
            return Err(ConfigError::Invalid(format!(
                "start_s must be finite and >= 0, got {}",
                self.start_s
            )));
        }
        if self.truth_every == 0 {
            return Err(ConfigError::Invalid("truth_every must be at least 1".into()));
        }
        positive("wait_timeout_s", self.wait_timeout_s)?;
        positive("command_timeout_s", self.command_timeout_s)?;
        positive("metrics_interval_s", self.metrics_interval_s)?;
        if self.control == ControlSource::External && self.plants.is_some() {
            return Err(ConfigError::Invalid("control = \"external\" runs one plant, not a fleet".into()));
        }
        for name in &self.wait_for {
            name.parse::<Service>().map_err(ConfigError::Invalid)?;
        }
        Ok(self)
    }
}

impl SimConfig {
    /// The ids of the plants simulated.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] for an invalid id.
    pub fn plant_ids(&self) -> Result<Vec<PlantId>, ConfigError> {
        let invalid = |e: crate::topics::InvalidPlantId| ConfigError::Invalid(e.to_string());
        let prefix = PlantId::new(&self.plant).map_err(invalid)?;
        match self.plants {
            None => Ok(vec![prefix]),
            Some(m) => (0..m).map(|i| fleet_member(&prefix, i).map_err(invalid)).collect(),
        }
    }
}

/// `lifelong-mpc`'s file (schema: `schemas/mpc-service.schema.json`).
///
/// ```toml
/// plant = "reactor2"
/// model = "models/lstm.json"
/// scenario = "scenarios/control/reactor2.toml"
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct MpcServiceConfig {
    /// Plant id of the keys.
    pub plant: String,
    /// The model file the controller predicts with until the adapter's weights come.
    pub model: PathBuf,
    /// The closed-loop scenario whose control section, setpoints and initial inputs the
    /// controller runs; none: `scenarios/control/<system>.toml` of the model's plant.
    pub scenario: Option<PathBuf>,
    /// Period of the metrics on `mpc/metrics` (s).
    pub metrics_interval_s: f64,
    /// At start, how long to wait for the adapter's answer on `weights/latest` (s); without
    /// one the controller starts from the model file.
    pub latest_timeout_s: f64,
}

impl Default for MpcServiceConfig {
    fn default() -> Self {
        Self {
            plant: crate::topics::DEFAULT_PLANT.into(),
            model: PathBuf::from("models/lstm.json"),
            scenario: None,
            metrics_interval_s: 1.0,
            latest_timeout_s: 2.0,
        }
    }
}

impl MpcServiceConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the field.
    pub fn validate(self) -> Result<Self, ConfigError> {
        PlantId::new(&self.plant).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        positive("metrics_interval_s", self.metrics_interval_s)?;
        positive("latest_timeout_s", self.latest_timeout_s)?;
        Ok(self)
    }
}

fn positive(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::Invalid(format!("{field} must be finite and > 0, got {value}")))
    }
}

/// Parses `FROM:UNTIL` seconds (e.g. `100:200`; `inf` for no end), the form of every
/// `--adapt-between` flag.
///
/// # Errors
/// [`ConfigError::Interval`] naming the part that is not a number, or the whole text if it
/// has no `:`.
pub fn parse_seconds_interval(text: &str) -> Result<[f64; 2], ConfigError> {
    let refused = |part: &str, expected| ConfigError::Interval { part: part.to_string(), expected };
    let (a, b) = text.split_once(':').ok_or_else(|| refused(text, "FROM:UNTIL"))?;
    let parse = |v: &str| v.trim().parse::<f64>().map_err(|_| refused(v, "a number"));
    Ok([parse(a)?, parse(b)?])
}

#[cfg(test)]
mod interval_tests {
    use super::*;

    #[test]
    fn an_interval_is_two_numbers_and_a_refusal_names_the_part_at_fault() {
        assert_eq!(parse_seconds_interval("100:inf"), Ok([100.0, f64::INFINITY]));
        let refused = |text| parse_seconds_interval(text).unwrap_err();
        assert_eq!(refused("100").to_string(), "'100' is not FROM:UNTIL");
        assert_eq!(refused("100:x"), ConfigError::Interval { part: "x".into(), expected: "a number" });
        assert_eq!(refused("100:x").to_string(), "'x' is not a number");
    }
}
