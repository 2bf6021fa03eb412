//! The services' TOML configuration files. Each binary reads one (`--config FILE.toml`), then
//! applies its flags on top, then validates the result once at startup.

use crate::adaptation::AdapterConfig;
use crate::topics::{PlantId, Service};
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
    /// Plant id of the keys.
    pub plant: String,
    /// The model file to start from.
    pub model: PathBuf,
    /// Directory of the checkpoint; none: no checkpoint, no resume.
    pub checkpoint_dir: Option<PathBuf>,
    /// Period of the metrics [s].
    pub metrics_interval_s: f64,
    /// Shortest interval between two log lines about the same kind of bad sample [s].
    pub log_interval_s: f64,
    /// The moving-horizon adapter's settings.
    pub adapter: AdapterConfig,
}

impl Default for AdapterServiceConfig {
    fn default() -> Self {
        Self {
            plant: crate::topics::DEFAULT_PLANT.into(),
            model: PathBuf::from("models/lstm.json"),
            checkpoint_dir: None,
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
        PlantId::new(&self.plant).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        positive("metrics_interval_s", self.metrics_interval_s)?;
        positive("log_interval_s", self.log_interval_s)?;
        self.adapter.validate().map_err(|e| ConfigError::Invalid(format!("adapter: {e}")))?;
        Ok(self)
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
    /// Plant id of the keys.
    pub plant: String,
    /// Scenario file; none: the paper's drift scenario.
    pub scenario: Option<PathBuf>,
    /// Simulated seconds per wall-clock second: 1 is real time, 0 as fast as the subscribers
    /// take the samples.
    pub speed: f64,
    /// Simulated duration [s]; none: the scenario's.
    pub duration_s: Option<f64>,
    /// Publish from this plant time on [s]: the run before it is simulated but not sent, so a
    /// run can continue where an earlier one stopped (seq continues too).
    pub start_s: f64,
    /// Publish the truth every this many samples.
    pub truth_every: u64,
    /// Services whose liveliness tokens must be seen before the first sample (sim, adapter,
    /// recorder, replay).
    pub wait_for: Vec<String>,
    /// Longest wait for them [s]; past it the simulator fails.
    pub wait_timeout_s: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            plant: crate::topics::DEFAULT_PLANT.into(),
            scenario: None,
            speed: 1.0,
            duration_s: None,
            start_s: 0.0,
            truth_every: 1,
            wait_for: Vec::new(),
            wait_timeout_s: 30.0,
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
        for name in &self.wait_for {
            name.parse::<Service>().map_err(ConfigError::Invalid)?;
        }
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
/// A message naming the part that is not a number.
pub fn parse_seconds_interval(text: &str) -> Result<[f64; 2], String> {
    let (a, b) = text.split_once(':').ok_or_else(|| format!("'{text}' is not FROM:UNTIL"))?;
    let parse = |v: &str| v.trim().parse::<f64>().map_err(|_| format!("'{v}' is not a number"));
    Ok([parse(a)?, parse(b)?])
}
