//! `lifelong-mpc`'s command line and settings file (`MpcServiceConfig`, with the Zenoh keys),
//! and the settings, model and closed-loop scenario they make.

use anyhow::{bail, Context, Result};
use clap::Parser;
use lifelong::experiment::closed_loop::ControlScenario;
use lifelong::model_file::ModelFile;
use lifelong::service::MpcServiceConfig;
use services_common::files::read_text;
use services_common::settings::{CommonArgs, ServiceArgs};
use std::path::PathBuf;

/// Control a plant over Zenoh by model predictive control on its adapted model: answer each
/// io sample with a command, predicting with the weights the adapter keeps in force.
///
/// The settings file (--config) holds the keys of schemas/mpc-service.schema.json.
#[derive(Debug, Parser)]
#[command(name = "lifelong-mpc", version)]
pub struct Args {
    /// Model file the controller predicts with until the adapter's weights come (default:
    /// models/lstm.json); the adapter must start from the same one.
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Plant id in the keys: subscribes to lifelong/<ID>/io and lifelong/<ID>/weights,
    /// publishes lifelong/<ID>/command.
    #[arg(long, value_name = "ID")]
    plant: Option<String>,
    /// Closed-loop scenario whose control section (manipulated inputs, limits, weights,
    /// horizon), setpoint schedule and initial inputs the controller runs (default:
    /// scenarios/control/<system>.toml of the model's plant); the simulator runs the same file.
    #[arg(long, value_name = "FILE.toml")]
    scenario: Option<PathBuf>,
    /// Period of the metrics on lifelong/<ID>/mpc/metrics [s].
    #[arg(long, value_name = "SECONDS")]
    metrics_interval: Option<f64>,
    /// At start, wait this long at most for the adapter's weights/latest [s]; without an
    /// answer the controller starts from the model file.
    #[arg(long, value_name = "SECONDS")]
    latest_timeout: Option<f64>,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// What the controller runs with.
pub struct Settings {
    pub config: MpcServiceConfig,
    pub file: ModelFile,
    pub scenario: ControlScenario,
}

impl ServiceArgs for Args {
    type File = MpcServiceConfig;
    type Settings = Settings;

    fn common(&mut self) -> &mut CommonArgs {
        &mut self.common
    }

    fn merge(&self, mut c: MpcServiceConfig) -> Result<Settings> {
        c.model = self.model.clone().unwrap_or(c.model);
        c.plant = self.plant.clone().unwrap_or(c.plant);
        c.scenario = self.scenario.clone().or(c.scenario);
        c.metrics_interval_s = self.metrics_interval.unwrap_or(c.metrics_interval_s);
        c.latest_timeout_s = self.latest_timeout.unwrap_or(c.latest_timeout_s);
        let c = c.validate()?;
        let file =
            ModelFile::from_json(&read_text(&c.model)?).with_context(|| format!("{}", c.model.display()))?;
        let path = match &c.scenario {
            Some(path) => path.clone(),
            None => {
                let system: lifelong::plant::System = file.signals.name.parse().map_err(|_| {
                    anyhow::anyhow!(
                        "the model is of plant '{}', which has no shipped scenario",
                        file.signals.name
                    )
                })?;
                PathBuf::from(format!("scenarios/control/{system}.toml"))
            }
        };
        let scenario =
            ControlScenario::from_toml(&read_text(&path)?).with_context(|| format!("{}", path.display()))?;
        if file.signals.name != scenario.plant.system.signals().name {
            bail!(
                "{} runs {}, the model {} is of another plant",
                path.display(),
                scenario.plant.system,
                c.model.display()
            );
        }
        Ok(Settings { config: c, file, scenario })
    }
}
