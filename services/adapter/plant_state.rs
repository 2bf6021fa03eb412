//! A plant's adapter state on disk: made from the model file, resumed from the plant's
//! checkpoint, written back after every update (before the update is published) and at exit.

use anyhow::{Context, Result};
use lifelong::model_file::ModelFile;
use lifelong::service::{AdapterCore, AdapterServiceConfig, ServiceCheckpoint};
use lifelong::topics::PlantId;
use services_common::files;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where the plants' checkpoints live, and what a new plant starts from.
#[derive(Debug, Clone)]
pub struct PlantStates {
    file: Arc<ModelFile>,
    config: AdapterServiceConfig,
}

impl PlantStates {
    /// Checks the settings by making one core, and creates the checkpoint directory.
    pub fn new(file: ModelFile, config: AdapterServiceConfig) -> Result<Self> {
        AdapterCore::new(&file, config.adapter.clone())?;
        if let Some(dir) = &config.checkpoint_dir {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        Ok(Self { file: Arc::new(file), config })
    }

    /// The model file every plant starts from.
    pub fn file(&self) -> &ModelFile {
        &self.file
    }

    fn path(&self, plant: &PlantId) -> Option<PathBuf> {
        let dir = self.config.checkpoint_dir.as_ref()?;
        Some(dir.join(format!("{plant}.checkpoint.json")))
    }

    /// A plant's core: the model file's weights, resumed from the plant's checkpoint if there
    /// is one. A checkpoint that does not fit is refused and left as it is.
    pub fn open(&self, plant: &PlantId) -> Result<AdapterCore> {
        let mut core = AdapterCore::new(&self.file, self.config.adapter.clone())?;
        let Some(path) = self.path(plant) else { return Ok(core) };
        if path.exists() {
            resume(&mut core, &path)?;
        } else {
            tracing::debug!("{plant}: no checkpoint at {}, starting from the model file", path.display());
        }
        Ok(core)
    }

    /// Writes a plant's checkpoint (atomically: the old file or the new one, never half of
    /// one); a failure is logged, the adapter goes on.
    pub fn save(&self, plant: &PlantId, core: &AdapterCore) {
        let Some(path) = self.path(plant) else { return };
        let written = serde_json::to_vec(&core.checkpoint())
            .map_err(anyhow::Error::from)
            .and_then(|bytes| files::write_atomic_synced(&path, &bytes, self.config.checkpoint_fsync));
        if let Err(e) = written {
            tracing::error!("{plant}: checkpoint not written: {e:#}");
        }
    }
}

fn resume(core: &mut AdapterCore, path: &Path) -> Result<()> {
    let checkpoint = ServiceCheckpoint::from_json(&files::read_text(path)?)
        .with_context(|| format!("{} is not a checkpoint", path.display()))?;
    core.restore(&checkpoint).with_context(|| format!("{} (remove it to start afresh)", path.display()))?;
    tracing::info!("resumed from {} at version {}", path.display(), checkpoint.latest.version);
    Ok(())
}
