//! Python values to and from the library's serde types, through JSON text and Python's own
//! `json` module: the dicts Python sees are the library's files and messages as they are
//! written, field for field, and no second mapping of them has to be kept.

use crate::errors::value_error;
use pyo3::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// `value` as the Python object its JSON text reads as.
pub fn to_python<'py>(py: Python<'py>, value: &impl Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(value_error)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The JSON value of a Python object (`json.dumps` of it); NaN and infinities are refused, as
/// JSON has none.
///
/// # Errors
/// `TypeError` for an object `json` cannot write, `ValueError` for a non-finite number.
pub fn json_value(object: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let kwargs = pyo3::types::PyDict::new(object.py());
    kwargs.set_item("allow_nan", false)?;
    let text: String =
        object.py().import("json")?.call_method("dumps", (object,), Some(&kwargs))?.extract()?;
    serde_json::from_str(&text).map_err(value_error)
}

/// A serde type read from a JSON value, its error the library's message.
pub fn from_value<T: DeserializeOwned>(value: serde_json::Value) -> PyResult<T> {
    serde_json::from_value(value).map_err(value_error)
}
