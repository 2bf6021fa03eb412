//! The Python package `lifelong`: model files, their open-loop simulation and the
//! moving-horizon adapter, on numpy arrays, through the library's own types.
//!
//! # Layout
//! * `model`: [`Model`], a model file loaded, simulated, saved.
//! * `adapter`: [`Adapter`], the adapter daemon's core fed sample by sample, and [`Update`],
//!   what a window's solve gave.
//! * `recording`: a recording's io samples, read as `lifelong adapt-offline` reads them.
//! * `settings`: a preset and a dict of settings made into the adapter's settings.
//! * `json`: Python values to and from the library's serde types.
//! * `arrays`: numpy arrays in and out, their shapes checked.
//! * `errors`: the library's errors as Python exceptions, so nothing panics across the
//!   boundary.
//!
//! The adapter is the daemon's [`lifelong::service::AdapterCore`], the one `lifelong
//! adapt-offline` replays a recording through, so the same samples give the same weights bit
//! for bit.

mod adapter;
mod arrays;
mod errors;
mod json;
mod model;
mod recording;
mod settings;

pub use adapter::{Adapter, Update};
pub use model::Model;

use pyo3::prelude::*;

/// lifelong: recurrent plant models and their lifelong adaptation by moving-horizon weight
/// updates (Bonassi et al., ECC 2022). `Model` is a model file, simulated open loop;
/// `Adapter` adapts its weights sample by sample, as the adapter daemon does;
/// `recorded_io` reads a recording's io samples. See docs/export.md, "Python package".
#[pymodule]
#[pyo3(name = "lifelong")]
fn lifelong_python(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_class::<Model>()?;
    module.add_class::<Adapter>()?;
    module.add_class::<Update>()?;
    module.add_function(wrap_pyfunction!(recording::recorded_io, module)?)?;
    module.add("__version__", env!("CARGO_PKG_VERSION"))?;
    module.add("PRESETS", lifelong::adaptation::Preset::ALL.map(|(name, _)| name).to_vec())?;
    Ok(())
}
