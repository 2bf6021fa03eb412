//! numpy arrays in and out. Anything numpy can make a float64 array of is taken (lists, integer
//! arrays), and its shape is checked here, before the library sees it, so that a wrong shape is
//! a `ValueError` that says which shape was expected.

use crate::errors::value_error;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// The rows of a 2-D array of `columns` columns, `what` naming it in the error.
///
/// # Errors
/// `ValueError` for another number of dimensions or columns.
pub fn rows(
    array: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    columns: usize,
    what: &str,
) -> PyResult<Vec<Vec<f64>>> {
    let shape = array.shape();
    if shape.len() != 2 || shape[1] != columns {
        return Err(value_error(format!(
            "{what} must be a T x {columns} array, got shape {}",
            shape_text(shape)
        )));
    }
    let view = array.as_array();
    Ok(view.rows().into_iter().map(|row| row.iter().copied().collect()).collect())
}

/// The values of a 1-D array, `what` naming it in the error; its length is the library's to
/// check, which names what the model takes.
///
/// # Errors
/// `ValueError` for another number of dimensions.
pub fn values(array: &PyArrayLikeDyn<'_, f64, AllowTypeChange>, what: &str) -> PyResult<Vec<f64>> {
    let shape = array.shape();
    if shape.len() != 1 {
        return Err(value_error(format!("{what} must be a 1-D array, got shape {}", shape_text(shape))));
    }
    Ok(array.as_array().iter().copied().collect())
}

/// A T x `columns` array of `flat` (row-major) values.
pub fn matrix<'py>(py: Python<'py>, flat: Vec<f64>, columns: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = flat.len().checked_div(columns).unwrap_or(0);
    PyArray1::from_vec(py, flat).reshape([rows, columns])
}

/// A 1-D array of `values`.
pub fn vector<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, values)
}

/// A shape as numpy prints it: `(5,)`, `(3, 2)`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")),
    }
}
