//! `lifelong-adapter`'s command line and settings file (`AdapterServiceConfig`, with the Zenoh
//! keys), and the settings they make.

use anyhow::Result;
use clap::Parser;
use lifelong::adaptation::{Preset, WindowLoss};
use lifelong::service::AdapterServiceConfig;
use services_common::settings::{CommonArgs, ServiceArgs};
use std::path::PathBuf;

/// Adapt a plant model online from the samples published over Zenoh.
///
/// The settings file (--config) holds the keys of schemas/adapter-service.schema.json.
#[derive(Debug, Parser)]
#[command(name = "lifelong-adapter", version)]
pub struct Args {
    /// Model file to start from (default: models/lstm.json).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Directory of the checkpoint, written with every update and resumed from at start.
    #[arg(long, value_name = "DIR")]
    checkpoint_dir: Option<PathBuf>,
    /// Plant id in the keys, for one plant.
    #[arg(long, value_name = "ID", conflicts_with = "plants")]
    plant: Option<String>,
    /// Serve every plant matching this pattern, '*' standing for any characters
    /// (e.g. 'reactor2-*'); several adapters share a fleet by disjoint patterns.
    #[arg(long, value_name = "PATTERN")]
    plants: Option<String>,
    /// Name of this adapter: the key of its fleet status, lifelong/<NAME>/fleet.
    #[arg(long, value_name = "NAME")]
    name: Option<String>,
    /// Worker threads solving windows (default: one per core).
    #[arg(long, value_name = "W")]
    workers: Option<usize>,
    /// Write checkpoints without fsync: they survive the adapter being killed, not a power
    /// loss (for large fleets).
    #[arg(long)]
    no_fsync: bool,
    /// Named adapter settings to start from, before the flags below: `default` (the setting
    /// the scenario suite chose: split readout prior, Huber's loss, a prior that follows the
    /// measurement noise and probation) or `paper` (the paper's μ = 0.1, N = 10).
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    preset: Option<Preset>,
    /// N: samples per window.
    #[arg(long)]
    horizon: Option<usize>,
    /// μ: weight of the prior.
    #[arg(long)]
    mu: Option<f64>,
    /// Count the window's residuals by Huber's loss with this threshold K (in units of their
    /// running median size) instead of squaring them: a model that is already right then stays
    /// so while the plant does not move (0.1 is a good start).
    #[arg(long, value_name = "K")]
    huber: Option<f64>,
    /// Update only for samples at t in [FROM, UNTIL) seconds (e.g. 100:200, the paper's drift);
    /// default: always.
    #[arg(long, value_name = "FROM:UNTIL", value_parser = lifelong::service::parse_seconds_interval)]
    adapt_between: Option<[f64; 2]>,
    /// Period of the metrics [s].
    #[arg(long, value_name = "SECONDS")]
    metrics_interval: Option<f64>,
    #[command(flatten)]
    pub common: CommonArgs,
}

impl ServiceArgs for Args {
    type File = AdapterServiceConfig;
    type Settings = AdapterServiceConfig;

    fn common(&mut self) -> &mut CommonArgs {
        &mut self.common
    }

    fn merge(&self, mut c: AdapterServiceConfig) -> Result<AdapterServiceConfig> {
        if let Some(preset) = self.preset {
            c.adapter = preset.config();
        }
        c.model = self.model.clone().unwrap_or(c.model);
        c.checkpoint_dir = self.checkpoint_dir.clone().or(c.checkpoint_dir);
        c.plant = self.plant.clone().unwrap_or(c.plant);
        c.plants = self.plants.clone().or(c.plants);
        c.name = self.name.clone().unwrap_or(c.name);
        c.workers = self.workers.unwrap_or(c.workers);
        c.checkpoint_fsync &= !self.no_fsync;
        c.adapter.horizon = self.horizon.unwrap_or(c.adapter.horizon);
        c.adapter.mu = self.mu.unwrap_or(c.adapter.mu);
        if let Some(k) = self.huber {
            c.adapter.loss = WindowLoss::huber(k);
        }
        c.adapter.adapt_between_s = self.adapt_between.or(c.adapter.adapt_between_s);
        c.metrics_interval_s = self.metrics_interval.unwrap_or(c.metrics_interval_s);
        Ok(c.validate()?)
    }
}
