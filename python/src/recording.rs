//! `lifelong.recorded_io`: a recording's io samples of one plant as numpy arrays, read with the
//! library's MCAP reader and message checks, so that a notebook can look at what a plant sent
//! or feed it to `lifelong.Adapter` as `lifelong adapt-offline` feeds it to the daemon's core.

use crate::arrays::matrix;
use crate::errors::{file_value_error, io_error};
use lifelong::messages::{decode, IoSample};
use lifelong::recording::Recording;
use lifelong::topics::{io_key, PlantId};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The io samples of `plant` in the MCAP recording at `path`, in recorded order: a dict of
/// `seq` (uint64), `t` (seconds), `u` (T x n_u) and `y` (T x n_y). A payload that is not a
/// valid io sample is left out, as the adapter refuses it.
///
/// Raises `ValueError` for a file that is not a recording, an invalid plant id, or samples
/// of differing lengths; `OSError` for a file that cannot be read.
#[pyfunction]
#[pyo3(signature = (path, plant = "reactor2"))]
pub fn recorded_io<'py>(py: Python<'py>, path: PathBuf, plant: &str) -> PyResult<Bound<'py, PyDict>> {
    let plant = PlantId::new(plant).map_err(crate::errors::value_error)?;
    let bytes = std::fs::read(&path).map_err(|e| io_error(&path, e))?;
    let recording = Recording::from_bytes(&bytes).map_err(|e| file_value_error(&path, e))?;
    let key = io_key(&plant);
    let samples: Vec<IoSample> =
        recording.on_topic(&key).filter_map(|m| decode::<IoSample>(&m.data).ok()).collect();
    let (n_u, n_y) = samples.first().map_or((0, 0), |s| (s.u.len(), s.y.len()));
    if let Some(s) = samples.iter().find(|s| s.u.len() != n_u || s.y.len() != n_y) {
        return Err(file_value_error(
            &path,
            format!(
                "io sample seq {} has {} inputs and {} outputs, the first {n_u} and {n_y}",
                s.seq,
                s.u.len(),
                s.y.len()
            ),
        ));
    }
    let out = PyDict::new(py);
    out.set_item("seq", PyArray1::from_iter(py, samples.iter().map(|s| s.seq)))?;
    out.set_item("t", PyArray1::from_iter(py, samples.iter().map(|s| s.t)))?;
    out.set_item("u", matrix(py, samples.iter().flat_map(|s| s.u.iter().copied()).collect(), n_u)?)?;
    out.set_item("y", matrix(py, samples.iter().flat_map(|s| s.y.iter().copied()).collect(), n_y)?)?;
    Ok(out)
}
