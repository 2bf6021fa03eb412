//! `lifelong-sim`'s command line and settings file (`SimConfig`, with the Zenoh keys), and the
//! settings and scenario they make.

use anyhow::{bail, Context, Result};
use clap::Parser;
use lifelong::experiment::closed_loop::ControlScenario;
use lifelong::plant::System;
use lifelong::scenario::Scenario;
use lifelong::service::{ControlSource, SimConfig};
use services_common::files::read_text;
use services_common::settings::{CommonArgs, ServiceArgs};
use std::path::PathBuf;

/// Simulate a plant (reactor 2 or the quadruple tank) through a drift scenario and publish its
/// samples over Zenoh.
///
/// The settings file (--config) holds the keys of schemas/sim-service.schema.json.
#[derive(Debug, Parser)]
#[command(name = "lifelong-sim", version)]
pub struct Args {
    /// Scenario file (default: the benchmark drift of --system: for reactor 2 the paper's);
    /// with --control external a closed-loop scenario (default:
    /// scenarios/control/<system>.toml).
    #[arg(long, value_name = "FILE.toml")]
    scenario: Option<PathBuf>,
    /// The simulated plant when no scenario file names one: reactor2 or quadtank.
    #[arg(long, value_name = "SYSTEM")]
    system: Option<System>,
    /// Simulated seconds per second: 1 real time, 0 as fast as the subscribers take them.
    #[arg(long)]
    speed: Option<f64>,
    /// Simulated duration [s] (default: the scenario's).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Publish from this plant time on [s] (the run before it is simulated, not sent).
    #[arg(long, value_name = "SECONDS")]
    start: Option<f64>,
    /// Seed of the excitation and noise (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Plant id in the keys; with --plants, the prefix of the fleet's ids.
    #[arg(long, value_name = "ID")]
    plant: Option<String>,
    /// Simulate M plants, <plant>-0000 ... (plant i with seed + i).
    #[arg(long, value_name = "M")]
    plants: Option<usize>,
    /// With --plants: scale each plant's drift by a factor drawn in [1 - SPREAD, 1 + SPREAD].
    #[arg(long, value_name = "SPREAD")]
    drift_spread: Option<f64>,
    /// Publish the truth every this many samples.
    #[arg(long, value_name = "K")]
    truth_every: Option<u64>,
    /// Wait for these services' liveliness tokens before the first sample (adapter,recorder).
    #[arg(long, value_delimiter = ',', value_name = "SERVICE,...")]
    wait_for: Option<Vec<String>>,
    /// Longest wait for them [s].
    #[arg(long, value_name = "SECONDS")]
    wait_timeout: Option<f64>,
    /// Where the manipulated inputs come from: `scenario` (its excitation, open loop) or
    /// `external` (the controller's lifelong/<plant>/command, closed loop: the other inputs
    /// follow the closed-loop scenario's disturbance schedule, the last command is held when
    /// the next one is late, and late and missing commands are counted on
    /// lifelong/<plant>/sim/metrics).
    #[arg(long, value_name = "SOURCE")]
    control: Option<ControlSource>,
    /// With --control external: the longest wait for the command answering a sample, from its
    /// publication [s] (paced, the simulator also waits until the next sample is due); past
    /// it the last command is held and the sample counted missing. Default 1.
    #[arg(long, value_name = "SECONDS")]
    command_timeout: Option<f64>,
    /// With --control external: period of the loop metrics [s].
    #[arg(long, value_name = "SECONDS")]
    metrics_interval: Option<f64>,
    #[command(flatten)]
    pub common: CommonArgs,
}

impl ServiceArgs for Args {
    type File = SimConfig;
    /// The settings, the plant run, and in closed loop its closed-loop scenario.
    type Settings = (SimConfig, Scenario, Option<ControlScenario>);

    fn common(&mut self) -> &mut CommonArgs {
        &mut self.common
    }

    /// The settings, and the scenario they run (its file read, its duration and seed set).
    fn merge(&self, mut c: SimConfig) -> Result<(SimConfig, Scenario, Option<ControlScenario>)> {
        c.scenario = self.scenario.clone().or(c.scenario);
        c.speed = self.speed.unwrap_or(c.speed);
        c.duration_s = self.duration.or(c.duration_s);
        c.start_s = self.start.unwrap_or(c.start_s);
        c.plant = self.plant.clone().unwrap_or(c.plant);
        c.plants = self.plants.or(c.plants);
        c.drift_spread = self.drift_spread.unwrap_or(c.drift_spread);
        c.truth_every = self.truth_every.unwrap_or(c.truth_every);
        c.wait_for = self.wait_for.clone().unwrap_or(c.wait_for);
        c.wait_timeout_s = self.wait_timeout.unwrap_or(c.wait_timeout_s);
        c.control = self.control.unwrap_or(c.control);
        c.command_timeout_s = self.command_timeout.unwrap_or(c.command_timeout_s);
        c.metrics_interval_s = self.metrics_interval.unwrap_or(c.metrics_interval_s);
        let c = c.validate()?;
        if c.control == ControlSource::External {
            let system = self.system.unwrap_or_default();
            let path = c
                .scenario
                .clone()
                .unwrap_or_else(|| PathBuf::from(format!("scenarios/control/{system}.toml")));
            let mut control = ControlScenario::from_toml(&read_text(&path)?)
                .with_context(|| format!("{}", path.display()))?;
            if let Some(system) = self.system.filter(|&s| s != control.plant.system) {
                bail!("--system {system}, but the scenario runs {}", control.plant.system);
            }
            control.plant.duration_s = c.duration_s.unwrap_or(control.plant.duration_s);
            control.plant.seed = self.seed.unwrap_or(control.plant.seed);
            control.plant = control.plant.validate()?;
            return Ok((c, control.plant.clone(), Some(control)));
        }
        let mut scenario = match &c.scenario {
            Some(path) => toml::from_str::<Scenario>(&read_text(path)?)
                .with_context(|| format!("{}", path.display()))?,
            None => Scenario::benchmark(self.system.unwrap_or_default()),
        };
        if let Some(system) = self.system.filter(|&s| s != scenario.system) {
            bail!("--system {system}, but the scenario runs {}", scenario.system);
        }
        scenario.duration_s = c.duration_s.unwrap_or(scenario.duration_s);
        scenario.seed = self.seed.unwrap_or(scenario.seed);
        Ok((c, scenario.validate()?, None))
    }
}
