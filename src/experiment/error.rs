//! Why a sweep could not be run.

use crate::adaptation::SettingsError;
use crate::models::ModelError;
use crate::plant::System;

/// Why the sweep's drift experiment could not be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The scenario runs another plant than the one the model is of.
    #[error("the scenario runs {scenario}, the model is of {model}")]
    OtherPlant {
        /// The scenario's plant.
        scenario: System,
        /// The model's plant.
        model: System,
    },
    /// The stationary plants hold reactor 2's drift of kA, which the other plants do not have.
    #[error("the stationary plants hold reactor 2's kA; there are none of {system} yet")]
    NoStationaryPlants {
        /// The model's plant.
        system: System,
    },
    /// An adapter setting of a row was refused.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The model refused its weights or the data.
    #[error(transparent)]
    Model(#[from] ModelError),
}
