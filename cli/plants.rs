//! Which simulated plant a command runs, and where that plant's shipped models are.

use anyhow::{bail, Result};
use lifelong::model_file::ModelFile;
use lifelong::plant::System;
use std::path::PathBuf;

/// A shipped model of a plant: `models/<name>.json` for reactor 2 (the paper's, first),
/// `models/<plant>/<name>.json` for the others.
pub fn shipped_model(system: System, name: &str) -> PathBuf {
    match system {
        System::Reactor2 => PathBuf::from(format!("models/{name}.json")),
        other => PathBuf::from(format!("models/{other}/{name}.json")),
    }
}

/// The simulated plant a model was trained on, named by its signals; an error for a model of
/// a plant that only logs describe (its experiments need data, not a simulator).
pub fn simulated_system(file: &ModelFile) -> Result<System> {
    match file.signals.name.parse::<System>() {
        Ok(system) => Ok(system),
        Err(_) => bail!(
            "the model is of plant '{}', which lifelong does not simulate (it simulates reactor2 and quadtank)",
            file.signals.name
        ),
    }
}

/// The plant of `file`, checked against the one asked for on the command line.
pub fn check_system(file: &ModelFile, asked: Option<System>) -> Result<System> {
    let system = simulated_system(file)?;
    if let Some(asked) = asked.filter(|&a| a != system) {
        bail!("--system {asked}, but the model is of {system}");
    }
    Ok(system)
}
