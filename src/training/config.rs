//! Training settings, with the defaults the shipped models were trained with.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Why training settings were refused: the setting at fault, by its name in a settings file
/// (`learning_rate`, `batch_size`, ...), and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct TrainingSettingsError {
    /// The setting at fault.
    pub setting: &'static str,
    /// What is wrong, in a sentence that names the setting.
    pub reason: String,
}

fn invalid(setting: &'static str, reason: impl Into<String>) -> TrainingSettingsError {
    TrainingSettingsError { setting, reason: reason.into() }
}

/// How a model is fitted to sequences. Every field has a default; files and flags override some.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct TrainingConfig {
    /// Seed of the initial weights, the subsequence cuts and the batch order.
    pub seed: u64,
    /// Maximum number of Adam epochs (passes over the training subsequences).
    pub epochs: usize,
    /// Adam step size at the first epoch.
    pub learning_rate: f64,
    /// Adam step size at the last epoch (cosine decay in between).
    pub final_learning_rate: f64,
    /// Subsequences per Adam step; their gradients are computed in parallel.
    pub batch_size: usize,
    /// Length of a truncated training subsequence, in samples.
    pub subsequence_len: usize,
    /// Samples at the start of each subsequence that the loss ignores (the state starts at 0).
    pub subsequence_washout: usize,
    /// Washout of the full-length sequences used for validation and polishing (10 s).
    pub washout: usize,
    /// Fraction of the training sequences held out for early stopping (the last ones), when the
    /// dataset has no validation split of its own.
    pub validation_fraction: f64,
    /// Epochs without a better validation loss before Adam stops.
    pub patience: usize,
    /// Largest gradient norm of one Adam step; longer gradients are scaled down.
    pub clip_norm: f64,
    /// Weight of the δISS penalty max(0, residual + margin)²; 0 turns it off.
    pub stability_penalty: f64,
    /// Margin the penalty asks of the δISS residual.
    pub stability_margin: f64,
    /// L-BFGS iterations on the full sequences after Adam (the second-order polish); 0 = none.
    pub polish_iterations: usize,
    /// Pairs kept by L-BFGS.
    pub polish_memory: usize,
    /// Wall-clock budget in seconds for the whole training; 0 = none. The best model so far is kept.
    pub max_seconds: f64,
}

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            epochs: 300,
            learning_rate: 1e-2,
            final_learning_rate: 1e-4,
            batch_size: 8,
            subsequence_len: 300,
            subsequence_washout: 50,
            washout: crate::data::WASHOUT_SAMPLES,
            validation_fraction: 0.1,
            patience: 60,
            clip_norm: 1.0,
            stability_penalty: 0.0,
            stability_margin: 0.01,
            polish_iterations: 1200,
            polish_memory: 20,
            max_seconds: 0.0,
        }
    }
}

impl TrainingConfig {
    /// Checks the settings against each other.
    ///
    /// # Errors
    /// [`TrainingSettingsError`] naming the first setting out of range.
    pub fn validate(&self) -> Result<(), TrainingSettingsError> {
        let positive = [
            ("learning_rate", self.learning_rate),
            ("final_learning_rate", self.final_learning_rate),
            ("clip_norm", self.clip_norm),
        ];
        if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Err(invalid(name, format!("{name} must be positive, got {v}")));
        }
        if self.batch_size == 0 || self.polish_memory == 0 {
            let setting = if self.batch_size == 0 { "batch_size" } else { "polish_memory" };
            return Err(invalid(setting, "batch_size and polish_memory must be at least 1"));
        }
        if self.subsequence_washout >= self.subsequence_len {
            return Err(invalid(
                "subsequence_washout",
                "subsequence_washout must be shorter than subsequence_len",
            ));
        }
        if !(0.0..1.0).contains(&self.validation_fraction) {
            return Err(invalid("validation_fraction", "validation_fraction must be in [0, 1)"));
        }
        if !(self.stability_penalty >= 0.0 && self.max_seconds >= 0.0) {
            let setting = if self.stability_penalty >= 0.0 { "max_seconds" } else { "stability_penalty" };
            return Err(invalid(setting, "stability_penalty and max_seconds must be >= 0"));
        }
        Ok(())
    }
}
