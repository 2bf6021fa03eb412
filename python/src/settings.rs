//! The adapter's settings from Python: a preset by name, and a dict whose keys replace the
//! preset's top-level settings (`horizon`, `mu`, `prior`, `gate`, `probation`, ...; a table
//! such as `prior` is replaced whole), checked as a settings file is: an unknown key or a value
//! out of range is a `ValueError` with the library's message.

use crate::errors::value_error;
use crate::json::{from_value, json_value};
use lifelong::adaptation::{AdapterConfig, Preset};
use pyo3::prelude::*;

/// The settings of `preset` with `overrides` applied, validated.
///
/// # Errors
/// `ValueError` for an unknown preset, a `settings` that is not a dict, an unknown setting or
/// an invalid value.
pub fn adapter_config(preset: &str, overrides: Option<&Bound<'_, PyAny>>) -> PyResult<AdapterConfig> {
    let preset: Preset = preset.parse().map_err(value_error)?;
    let mut config = preset.config();
    if let Some(overrides) = overrides.filter(|o| !o.is_none()) {
        let serde_json::Value::Object(overrides) = json_value(overrides)? else {
            return Err(value_error("settings must be a dict of adapter settings"));
        };
        let serde_json::Value::Object(mut settings) = serde_json::to_value(&config).map_err(value_error)?
        else {
            return Err(value_error("the preset's settings are not a table"));
        };
        settings.extend(overrides);
        config = from_value(serde_json::Value::Object(settings))?;
    }
    config.validate().map_err(|e| value_error(format!("adapter settings: {e}")))?;
    Ok(config)
}
