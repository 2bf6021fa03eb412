//! The checks the services' `merge` share: a setting that must be given somewhere, and numbers
//! that must lie in their domain. Each refusal names the setting.

use anyhow::{anyhow, Result};

/// The flag's value, else the file's; `missing` tells the user how to give one.
///
/// # Errors
/// `missing`, when neither gives the setting.
pub fn required<T>(flag: Option<T>, file: Option<T>, missing: &str) -> Result<T> {
    flag.or(file).ok_or_else(|| anyhow!("{missing}"))
}

/// `value` when finite and > 0.
///
/// # Errors
/// The setting `name` and its value otherwise.
pub fn positive(name: &str, value: f64) -> Result<f64> {
    match value.is_finite() && value > 0.0 {
        true => Ok(value),
        false => Err(anyhow!("{name} must be finite and > 0, got {value}")),
    }
}

/// `value` when finite and >= 0.
///
/// # Errors
/// The setting `name` and its value otherwise.
pub fn non_negative(name: &str, value: f64) -> Result<f64> {
    match value.is_finite() && value >= 0.0 {
        true => Ok(value),
        false => Err(anyhow!("{name} must be finite and >= 0, got {value}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_number_is_named_with_its_value() {
        assert_eq!(positive("rate", 2.0).unwrap(), 2.0);
        assert_eq!(non_negative("rate", 0.0).unwrap(), 0.0);
        assert_eq!(positive("rate", 0.0).unwrap_err().to_string(), "rate must be finite and > 0, got 0");
        assert!(non_negative("rate", f64::NAN).unwrap_err().to_string().contains("rate"));
        assert_eq!(required(None, Some(3), "give it").unwrap(), 3);
        assert_eq!(required(Some(1), Some(3), "give it").unwrap(), 1);
        assert_eq!(required::<u8>(None, None, "give it").unwrap_err().to_string(), "give it");
    }
}
