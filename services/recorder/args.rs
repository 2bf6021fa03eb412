//! `lifelong-recorder`'s command line and settings file (its flags by name, with the Zenoh
//! keys), and the settings they make.

use anyhow::Result;
use clap::Parser;
use lifelong::recording::SplitPolicy;
use lifelong::topics::{self, PlantId};
use serde::Deserialize;
use services_common::settings::{positive, required, CommonArgs, List, ServiceArgs};
use std::path::PathBuf;

/// Record Zenoh messages into an MCAP file.
///
/// The settings file (--config) holds the flags below by name, e.g. `max_size = 100000000`.
#[derive(Debug, Parser)]
#[command(name = "lifelong-recorder", version, args_override_self = true)]
pub struct Args {
    /// Output file (with splitting: <stem>_0.mcap, <stem>_1.mcap, … beside it); here or in the
    /// settings file.
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Key expressions to record, comma-separated (default: lifelong/**).
    #[arg(long, value_delimiter = ',', value_name = "KEYEXPR,...")]
    keys: Option<Vec<String>>,
    /// Start a new file when this one reaches this size [bytes].
    #[arg(long, value_name = "BYTES")]
    max_size: Option<u64>,
    /// Start a new file when this one spans this long [s].
    #[arg(long, value_name = "SECONDS")]
    max_duration: Option<f64>,
    /// Plant id of the liveliness token (default: reactor2).
    #[arg(long, value_name = "ID")]
    plant: Option<String>,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// The recorder's settings file: its flags by name.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecorderFile {
    /// `--out`.
    out: Option<PathBuf>,
    /// `--keys`.
    keys: List,
    /// `--max-size`.
    max_size: Option<u64>,
    /// `--max-duration`.
    max_duration: Option<f64>,
    /// `--plant`.
    plant: String,
}

impl Default for RecorderFile {
    fn default() -> Self {
        Self {
            out: None,
            keys: List(vec![topics::everything_key()]),
            max_size: None,
            max_duration: None,
            plant: topics::DEFAULT_PLANT.into(),
        }
    }
}

/// What the recorder runs with.
#[derive(Debug, Clone)]
pub struct RecorderSettings {
    /// The output file (the first of them, when split).
    pub out: PathBuf,
    /// The key expressions recorded.
    pub keys: Vec<String>,
    /// When to start a new file.
    pub policy: SplitPolicy,
    /// The plant of the liveliness token.
    pub plant: PlantId,
}

impl ServiceArgs for Args {
    type File = RecorderFile;
    type Settings = RecorderSettings;

    fn common(&mut self) -> &mut CommonArgs {
        &mut self.common
    }

    fn merge(&self, file: RecorderFile) -> Result<RecorderSettings> {
        let missing = "no output file: give --out FILE.mcap (or `out` in the settings file)";
        let out = required(self.out.clone(), file.out, missing)?;
        let max_duration =
            self.max_duration.or(file.max_duration).map(|s| positive("max_duration", s)).transpose()?;
        Ok(RecorderSettings {
            out,
            keys: self.keys.clone().unwrap_or(file.keys.into_vec()),
            policy: SplitPolicy {
                max_bytes: self.max_size.or(file.max_size),
                max_duration_ns: max_duration.map(|s| (s * 1e9) as u64),
            },
            plant: PlantId::new(self.plant.as_deref().unwrap_or(&file.plant))?,
        })
    }
}
