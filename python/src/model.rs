//! `lifelong.Model`: a model file (the network, its signals and normalisation, its
//! provenance), loaded, simulated open loop in physical units as `lifelong eval` simulates it,
//! and saved.

use crate::arrays::{matrix, rows, vector};
use crate::errors::{file_value_error, read_text, value_error, write_atomic};
use crate::json::to_python;
use lifelong::data::Sequence;
use lifelong::evaluation::predict;
use lifelong::model_file::ModelFile;
use lifelong::models::RecurrentModel;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::prelude::*;
use std::path::PathBuf;

/// A trained model: a model file's contents. Immutable; `with_theta` makes a copy with other
/// weights.
#[pyclass(module = "lifelong", frozen)]
#[derive(Debug, Clone)]
pub struct Model {
    pub(crate) file: ModelFile,
}

impl Model {
    /// The model of a checked model file.
    pub fn new(file: ModelFile) -> Self {
        Self { file }
    }

    /// The file's contents.
    pub fn file(&self) -> &ModelFile {
        &self.file
    }
}

#[pymethods]
impl Model {
    /// Reads and checks a model file (`lifelong train`'s, or one `save` wrote).
    ///
    /// Raises `ValueError` with the library's reason for a file that is not a model file,
    /// `OSError` for one that cannot be read.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let text = read_text(&path)?;
        ModelFile::from_json(&text).map(Self::new).map_err(|e| file_value_error(&path, e))
    }

    /// Reads and checks a model file's JSON text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        ModelFile::from_json(text).map(Self::new).map_err(value_error)
    }

    /// The model file's JSON text.
    fn to_json(&self) -> String {
        self.file.to_json()
    }

    /// Writes the model file (replacing `path` whole, or leaving it as it was).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        write_atomic(&path, &self.file.to_json())
    }

    /// The plant's signals as the model file holds them: `name`, `tau` (the sampling time,
    /// seconds), `inputs` and `outputs`, each a list of `{name, unit, min, max}` in the
    /// model's order.
    #[getter]
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.file.signals)
    }

    /// The map between physical units and the network's: `input_min`, `input_max`,
    /// `output_min`, `output_max`, each signal's range mapped to [-1, 1].
    #[getter]
    fn normalisation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.file.normalisation)
    }

    /// The model family: `lstm`, `gru`, `esn` or `nnarx`.
    #[getter]
    fn family(&self) -> &'static str {
        self.file.model.family().name()
    }

    /// Number of inputs, the columns of `simulate`'s `u`.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.file.model.n_inputs()
    }

    /// Number of outputs, the columns of `simulate`'s result.
    #[getter]
    fn n_outputs(&self) -> usize {
        self.file.model.n_outputs()
    }

    /// The sampling time τ, seconds.
    #[getter]
    fn tau(&self) -> f64 {
        self.file.signals.tau
    }

    /// The trained weights Θ, a copy, in the library's layout.
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.file.model.params())
    }

    /// The same model file with weights `theta` (as many as `theta` has).
    fn with_theta(&self, theta: PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<Self> {
        let theta = crate::arrays::values(&theta, "theta")?;
        if let Some(index) = theta.iter().position(|v| !v.is_finite()) {
            return Err(value_error(format!("theta contains a non-finite value at index {index}")));
        }
        let mut file = self.file.clone();
        file.model.set_params(&theta).map_err(value_error)?;
        Ok(Self::new(file))
    }

    /// The open-loop prediction of the outputs for inputs `u` (T x n_inputs, physical units)
    /// from the model's initial state: T x n_outputs, physical units, `y[k]` read out before
    /// `u[k]` acts. The library's `evaluation::predict`, the one `lifelong eval` scores.
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        u: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let inputs = rows(&u, self.file.model.n_inputs(), "u")?;
        let sequence = Sequence { inputs, outputs: Vec::new() };
        let file = &self.file;
        let outputs = py.detach(|| predict(file, &sequence)).map_err(value_error)?;
        matrix(py, outputs.into_iter().flatten().collect(), file.model.n_outputs())
    }

    fn __repr__(&self) -> String {
        let m = &self.file.model;
        format!(
            "lifelong.Model({} of {}, {} inputs, {} outputs, {} weights, tau {} s)",
            m.family().name(),
            self.file.signals.name,
            m.n_inputs(),
            m.n_outputs(),
            m.n_params(),
            self.file.signals.tau
        )
    }
}
