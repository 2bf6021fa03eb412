//! One window problem of a run, taken out of it: what `lifelong mhe` and the solver benchmark
//! solve again, away from the adapter.

use crate::adaptation::{
    Adapter, AdapterConfig, Sample, SettingsError, WindowProblemFile, PROBLEM_FORMAT_VERSION,
};
use crate::model_file::ModelFile;
use crate::models::{ModelError, RecurrentModel};

/// Why no window problem could be taken out of a run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WindowExportError {
    /// The adapter refused its settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The model refused the window's prior weights.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The adapter kept no problem of the window it solved.
    #[error("no window problem kept")]
    NotKept,
    /// The samples end before a window ends at or after `t_at`.
    #[error("no window ends at or after t = {t_at} s")]
    NoWindow {
        /// The time asked for (s).
        t_at: f64,
    },
}

/// The window problem that the adapter solves at the first window ending at or after `t_at`
/// (updates running from `t_start`), with the model at its prior weights.
///
/// # Errors
/// [`WindowExportError`] if the settings are invalid or no window ends by the last sample.
pub fn export_window(
    file: &ModelFile,
    config: &AdapterConfig,
    samples: &[Sample],
    t_start: f64,
    t_at: f64,
) -> Result<WindowProblemFile, WindowExportError> {
    let mut adapter = Adapter::for_model_file(file, config.clone())?;
    for sample in samples {
        let t = sample.t;
        adapter.set_updating(t >= t_start);
        if let Ok(Some(update)) = adapter.push(sample) {
            if t >= t_at {
                let problem = adapter.last_problem().cloned().ok_or(WindowExportError::NotKept)?;
                let mut model = file.clone();
                model.model.set_params(&problem.prior)?;
                return Ok(WindowProblemFile {
                    format_version: PROBLEM_FORMAT_VERSION,
                    model,
                    horizon: config.horizon,
                    mu: config.mu,
                    seq_end: update.seq_end,
                    problem,
                });
            }
        }
    }
    Err(WindowExportError::NoWindow { t_at })
}
