//! `lifelong-replay`'s command line and settings file (its flags by name, with the Zenoh keys),
//! and the settings they make.

use anyhow::{anyhow, Result};
use clap::Parser;
use lifelong::topics::{self, PlantId, Service};
use serde::Deserialize;
use services_common::settings::{non_negative, positive, required, CommonArgs, List, ServiceArgs};
use std::path::PathBuf;
use std::time::Duration;

/// Republish a recording over Zenoh.
///
/// The settings file (--config) holds the flags below by name, e.g. `rate = 0`, and the
/// `recording`.
#[derive(Debug, Parser)]
#[command(name = "lifelong-replay", version, args_override_self = true)]
pub struct Args {
    /// The recording; here or as `recording` in the settings file.
    #[arg(value_name = "FILE.mcap")]
    recording: Option<PathBuf>,
    /// Pace relative to the recording: 1 as recorded (the default), 2 twice as fast, 0 as fast
    /// as possible.
    #[arg(long)]
    rate: Option<f64>,
    /// Start again from the beginning at the end, until stopped.
    #[arg(long = "loop")]
    repeat: bool,
    /// Skip the first SECONDS of the recording.
    #[arg(long, value_name = "SECONDS")]
    start_offset: Option<f64>,
    /// Replay only topics matching these key expressions, comma-separated (default: all).
    #[arg(long, value_delimiter = ',', value_name = "KEYEXPR,...")]
    topics: Option<Vec<String>>,
    /// Wait for these services' liveliness tokens first (e.g. adapter).
    #[arg(long, value_delimiter = ',', value_name = "SERVICE,...")]
    wait_for: Option<Vec<String>>,
    /// Longest wait for them [s] (default: 30).
    #[arg(long, value_name = "SECONDS")]
    wait_timeout: Option<f64>,
    /// Plant id of the liveliness tokens (default: reactor2).
    #[arg(long, value_name = "ID")]
    plant: Option<String>,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// The replay's settings file: its flags by name, and the recording.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayFile {
    /// The recording (`FILE.mcap` on the command line).
    recording: Option<PathBuf>,
    /// `--rate`.
    rate: f64,
    /// `--loop`.
    #[serde(rename = "loop")]
    repeat: bool,
    /// `--start-offset`.
    start_offset: f64,
    /// `--topics`.
    topics: List,
    /// `--wait-for`.
    wait_for: List,
    /// `--wait-timeout`.
    wait_timeout: f64,
    /// `--plant`.
    plant: String,
}

impl Default for ReplayFile {
    fn default() -> Self {
        Self {
            recording: None,
            rate: 1.0,
            repeat: false,
            start_offset: 0.0,
            topics: List::default(),
            wait_for: List::default(),
            wait_timeout: 30.0,
            plant: topics::DEFAULT_PLANT.into(),
        }
    }
}

/// What the replay runs with.
#[derive(Debug, Clone)]
pub struct ReplaySettings {
    /// The recording.
    pub recording: PathBuf,
    /// Pace relative to the recording; 0: as fast as possible.
    pub rate: f64,
    /// Start again at the end.
    pub repeat: bool,
    /// Seconds of the recording skipped.
    pub start_offset_s: f64,
    /// Key expressions of the topics replayed; none: all.
    pub topics: Vec<String>,
    /// The services whose tokens are awaited.
    pub wait_for: Vec<Service>,
    /// Longest wait for them.
    pub wait_timeout: Duration,
    /// The plant of the liveliness tokens.
    pub plant: PlantId,
}

impl ServiceArgs for Args {
    type File = ReplayFile;
    type Settings = ReplaySettings;

    fn common(&mut self) -> &mut CommonArgs {
        &mut self.common
    }

    fn merge(&self, file: ReplayFile) -> Result<ReplaySettings> {
        let missing = "no recording: give FILE.mcap (or `recording` in the settings file)";
        let recording = required(self.recording.clone(), file.recording, missing)?;
        let wait_timeout = positive("wait_timeout", self.wait_timeout.unwrap_or(file.wait_timeout))?;
        let wait_for = self.wait_for.clone().unwrap_or(file.wait_for.into_vec());
        Ok(ReplaySettings {
            recording,
            rate: non_negative("rate", self.rate.unwrap_or(file.rate))?,
            repeat: self.repeat || file.repeat,
            start_offset_s: non_negative("start_offset", self.start_offset.unwrap_or(file.start_offset))?,
            topics: self.topics.clone().unwrap_or(file.topics.into_vec()),
            wait_for: wait_for
                .iter()
                .map(|s| s.parse().map_err(|e| anyhow!("wait_for: {e}")))
                .collect::<Result<_>>()?,
            wait_timeout: Duration::from_secs_f64(wait_timeout),
            plant: PlantId::new(self.plant.as_deref().unwrap_or(&file.plant))?,
        })
    }
}
