//! `lifelong.Adapter`: the adapter daemon's core ([`AdapterCore`]) fed one sample at a time,
//! as `lifelong-adapter` feeds it from Zenoh and `lifelong adapt-offline` from a recording, and
//! `lifelong.Update`, the weights message of a solved window.

use crate::arrays::{values, vector};
use crate::errors::{file_value_error, read_text, value_error, write_atomic};
use crate::json::to_python;
use crate::model::Model;
use crate::settings::adapter_config;
use lifelong::adaptation::AdapterConfig;
use lifelong::messages::{IoSample, MessageError, Weights};
use lifelong::service::{AdapterCore, ServiceCheckpoint};
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn};
use pyo3::prelude::*;
use std::path::PathBuf;

/// The moving-horizon adapter on one plant, starting from a model.
#[pyclass(module = "lifelong")]
#[derive(Debug)]
pub struct Adapter {
    core: AdapterCore,
    /// The model the adapter started from: its signals and normalisation stay, its weights are
    /// the ones in force.
    start: Model,
    /// The settings, for `settings` (the core keeps its copy in its checkpoint only).
    config: AdapterConfig,
    /// The seq a sample pushed without one gets: one after the last sample pushed.
    next_seq: u64,
}

#[pymethods]
impl Adapter {
    /// An adapter of `model` with the settings of `preset` (`"default"`, the suite's choice,
    /// or `"paper"`, the paper's N = 10, μ = 0.1), the top-level settings in the dict
    /// `settings` replacing the preset's.
    #[new]
    #[pyo3(signature = (model, preset = "default", settings = None))]
    fn new(model: &Model, preset: &str, settings: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let config = adapter_config(preset, settings)?;
        let core = AdapterCore::new(model.file(), config.clone()).map_err(value_error)?;
        Ok(Self { core, start: model.clone(), config, next_seq: 0 })
    }

    /// Feeds the sample of plant time `t` (seconds) with inputs `u` and measured outputs `y`
    /// (physical units, one value per signal). `seq` numbers the sample; by default it is one
    /// after the last sample pushed (0 first), and a seq that skips ahead is a gap, which
    /// restarts the window. Returns an `Update` when the sample closes a window, else `None`.
    ///
    /// Raises `ValueError` for a sample the adapter refuses (wrong length, a non-finite value,
    /// a seq not after the last one), with the adapter's reason, and for a negative `t`, which
    /// the io message refuses; the adapter is unchanged by it.
    #[pyo3(signature = (t, u, y, seq = None))]
    fn push(
        &mut self,
        py: Python<'_>,
        t: f64,
        u: PyArrayLikeDyn<'_, f64, AllowTypeChange>,
        y: PyArrayLikeDyn<'_, f64, AllowTypeChange>,
        seq: Option<u64>,
    ) -> PyResult<Option<Update>> {
        let seq = seq.unwrap_or(self.next_seq);
        if t < 0.0 {
            // The daemon never sees such a sample: decoding the io message refuses it.
            let why = MessageError::Invalid { field: "t", reason: format!("negative time {t}") };
            return Err(value_error(format!("sample refused ({}): {why}", why.reason())));
        }
        let sample = IoSample { seq, t, u: values(&u, "u")?, y: values(&y, "y")?, run: None };
        let core = &mut self.core;
        let result = py.detach(|| core.handle_sample(&sample));
        // A refused sample still took its seq; one pushed before the last one takes none.
        self.next_seq = self.next_seq.max(seq.saturating_add(1));
        Ok(result.map_err(value_error)?.map(Update::from))
    }

    /// The model in force: the starting model file with the weights in force.
    fn model(&self) -> Model {
        Model::new(self.core.adapted(self.start.file()))
    }

    /// The weights in force.
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.core.latest().theta)
    }

    /// The version of the weights in force (0: the model's own).
    #[getter]
    fn version(&self) -> u64 {
        self.core.version()
    }

    /// The settings in force, every one of them, as a settings file would write them.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.config)
    }

    /// What the adapter has seen: samples received and used, refused by reason, gaps, windows
    /// solved, updates refused.
    #[getter]
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.core.counters())
    }

    /// Writes the adapter's whole state to `path`: the checkpoint `lifelong-adapter` writes,
    /// which `restore` (or the daemon's `--checkpoint-dir`) resumes from.
    fn checkpoint(&self, path: PathBuf) -> PyResult<()> {
        let text = serde_json::to_string(&self.core.checkpoint()).map_err(value_error)?;
        write_atomic(&path, &text)
    }

    /// Resumes from a checkpoint written by an adapter of the same model and settings.
    ///
    /// Raises `ValueError` naming what does not fit; the adapter is then unchanged.
    fn restore(&mut self, path: PathBuf) -> PyResult<()> {
        let text = read_text(&path)?;
        let checkpoint = ServiceCheckpoint::from_json(&text).map_err(|e| file_value_error(&path, e))?;
        self.core.restore(&checkpoint).map_err(|e| file_value_error(&path, e))?;
        self.next_seq = self.core.metrics(0.0, 0).last_seq.map_or(0, |s| s + 1);
        Ok(())
    }

    fn __repr__(&self) -> String {
        let c = self.core.counters();
        format!(
            "lifelong.Adapter(version {}, {} samples used, {} windows solved, {} updates refused)",
            self.core.version(),
            c.used,
            c.windows,
            c.refused
        )
    }
}

/// What a solved window gave: the weights message the daemon publishes.
#[pyclass(module = "lifelong", frozen)]
#[derive(Debug, Clone)]
pub struct Update {
    /// Number of this update, from 1.
    #[pyo3(get)]
    pub version: u64,
    /// Seq of the window's last sample.
    #[pyo3(get)]
    pub seq_end: u64,
    /// Plant time of that sample, seconds.
    #[pyo3(get)]
    pub t: f64,
    /// True when the solution went into force.
    #[pyo3(get)]
    pub accepted: bool,
    /// True when the stability guard shrank the step.
    #[pyo3(get)]
    pub guarded: bool,
    /// The window's cost at the weights in force before, and at the solution (None if not
    /// finite).
    #[pyo3(get)]
    pub cost_before: Option<f64>,
    /// The window's cost at the solution.
    #[pyo3(get)]
    pub cost_after: Option<f64>,
    /// Solver iterations.
    #[pyo3(get)]
    pub iterations: u64,
    /// Why the solve ended (`cost_converged`, `max_iterations`, ...).
    #[pyo3(get)]
    pub termination: Option<String>,
    /// Wall-clock time of the solve, milliseconds.
    #[pyo3(get)]
    pub solve_ms: f64,
    theta: Vec<f64>,
    candidate: Option<Vec<f64>>,
}

impl From<Weights> for Update {
    fn from(w: Weights) -> Self {
        let termination = w
            .termination
            .and_then(|t| serde_json::to_value(t).ok())
            .and_then(|v| v.as_str().map(str::to_string));
        Self {
            version: w.version,
            seq_end: w.seq_end,
            t: w.t,
            accepted: w.accepted,
            guarded: w.guarded,
            cost_before: w.cost_before,
            cost_after: w.cost_after,
            iterations: w.iterations,
            termination,
            solve_ms: w.solve_ms,
            theta: w.theta,
            candidate: w.candidate,
        }
    }
}

#[pymethods]
impl Update {
    /// The weights in force after this update (the previous ones when it was refused).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.theta)
    }

    /// The weights a validation gate or probation kept out of force, or None.
    #[getter]
    fn candidate<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.candidate.as_deref().map(|c| vector(py, c))
    }

    fn __repr__(&self) -> String {
        format!(
            "lifelong.Update(version {}, seq_end {}, {}, {} iterations, {:.2} ms)",
            self.version,
            self.seq_end,
            if self.accepted { "accepted" } else { "refused" },
            self.iterations,
            self.solve_ms
        )
    }
}
