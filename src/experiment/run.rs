//! One adaptation run: an adapter started from a model file, fed a scenario's samples, with
//! updates enabled over an interval of the run.

use crate::adaptation::{Adapter, AdapterConfig, Sample, SettingsError, Update};
use crate::model_file::ModelFile;

/// What one adaptation run produced.
#[derive(Debug, Clone)]
pub struct AdaptationRun {
    /// Every update, in order.
    pub updates: Vec<Update>,
    /// The model file with the final weights.
    pub adapted: ModelFile,
}

/// Feeds `samples` to an adapter started from `file`'s model, with updates enabled for samples
/// whose time is in `[t_start, t_end)` (the config's `adapt_between_s` is replaced).
///
/// # Errors
/// [`SettingsError`] if the adapter settings are invalid.
pub fn run_adaptation(
    file: &ModelFile,
    config: &AdapterConfig,
    samples: &[Sample],
    t_start: f64,
    t_end: f64,
) -> Result<AdaptationRun, SettingsError> {
    let config = AdapterConfig { adapt_between_s: Some([t_start, t_end]), ..config.clone() };
    let mut adapter = Adapter::for_model_file(file, config)?;
    let mut updates = Vec::new();
    for sample in samples {
        if let Ok(Some(update)) = adapter.push(sample) {
            updates.push(update);
        }
    }
    let mut adapted = file.clone();
    adapted.model = adapter.model().clone();
    Ok(AdaptationRun { updates, adapted })
}
