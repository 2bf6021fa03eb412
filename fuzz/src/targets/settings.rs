//! An adapter service's settings file, read as `lifelong-adapter --config FILE.toml` reads it:
//! [`services_common::settings::parse`] into [`AdapterServiceConfig`] and the Zenoh keys, then
//! [`AdapterServiceConfig::validate`]. Settings that pass must build the adapter core the daemon
//! builds with them (on the shipped LSTM), and must write out and read back the same.

use super::sim::lstm;
use super::{ensure, Target, Verdict};
use crate::mutate::Format;
use lifelong::adaptation::{AdapterConfig, Preset};
use lifelong::model_file::ModelFile;
use lifelong::service::{AdapterCore, AdapterServiceConfig};

/// The shipped settings files (each an `[adapter]` table's contents).
const SETTINGS: [&str; 6] = [
    include_str!("../../../scenarios/settings/probation-reactor2.toml"),
    include_str!("../../../scenarios/settings/probation-quadtank.toml"),
    include_str!("../../../scenarios/settings/probation-relative-gain.toml"),
    include_str!("../../../scenarios/settings/probation-two-window-trials.toml"),
    include_str!("../../../scenarios/settings/probation-zone-hysteresis.toml"),
    include_str!("../../../scenarios/settings/probation-zone-memory.toml"),
];

/// A hand-written file as an operator writes one: comments, Zenoh keys, a fleet pattern.
const HANDWRITTEN: &str = "# A fleet adapter\nplants = \"reactor2-*\"\nname = \"adapter-a\"\nworkers = 2\n\
mode = \"client\"\nconnect = \"tcp/127.0.0.1:7447\"\nmetrics_interval_s = 0.5\n\n[adapter]\nhorizon = 10\nmu = 0.1\n";

/// The settings decoder and the model its cores are built on.
pub struct Settings {
    model: ModelFile,
}

impl Settings {
    /// The decoder, with the shipped LSTM to build cores on.
    pub fn new() -> Self {
        Self { model: lstm() }
    }
}

impl Target for Settings {
    fn name(&self) -> &'static str {
        "settings"
    }

    fn format(&self) -> Format {
        Format::Toml
    }

    fn corpus(&self) -> Vec<Vec<u8>> {
        let mut configs: Vec<AdapterServiceConfig> = [Preset::Default, Preset::Paper]
            .into_iter()
            .map(|p| AdapterServiceConfig { adapter: p.config(), ..AdapterServiceConfig::default() })
            .collect();
        for text in SETTINGS {
            let adapter: AdapterConfig = toml::from_str(text).expect("a shipped setting reads");
            configs.push(AdapterServiceConfig { adapter, ..AdapterServiceConfig::default() });
        }
        let mut corpus: Vec<Vec<u8>> = configs
            .iter()
            .map(|c| toml::to_string(c).expect("settings write as TOML").into_bytes())
            .collect();
        corpus.push(HANDWRITTEN.as_bytes().to_vec());
        corpus
    }

    fn check(&self, input: &[u8]) -> Verdict {
        let Ok(text) = std::str::from_utf8(input) else { return Verdict::Refused };
        let Ok((config, _zenoh)) = services_common::settings::parse::<AdapterServiceConfig>(text) else {
            return Verdict::Refused;
        };
        let Ok(config) = config.validate() else { return Verdict::Refused };
        Verdict::from_invariants(invariants(&config, &self.model))
    }
}

fn invariants(config: &AdapterServiceConfig, model: &ModelFile) -> Result<(), String> {
    if let Err(e) = AdapterCore::new(model, config.adapter.clone()) {
        return Err(format!("validated settings build no adapter core: {e}"));
    }
    let written = toml::to_string(config).map_err(|e| format!("validated settings do not write: {e}"))?;
    let back = AdapterServiceConfig::from_toml(&written)
        .map_err(|e| format!("written settings do not read: {e}"))?;
    ensure(back == *config, || "settings written and read back differ".into())?;
    back.validate().map(|_| ()).map_err(|e| format!("settings read back are refused: {e}"))
}
