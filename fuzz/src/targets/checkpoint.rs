//! An adapter checkpoint restored, as `lifelong-adapter` resumes a plant: the file's text read by
//! [`ServiceCheckpoint::from_json`], then [`AdapterCore::restore`] into a fresh core of the
//! shipped LSTM with the daemon's settings. A checkpoint that restores must leave finite
//! weights of the model's length, and the core must take its next sample (solving a window if
//! one closes) without a panic and with finite weights still.

use super::sim::{lstm, run};
use super::{all_finite, ensure, Target, Verdict};
use crate::mutate::Format;
use lifelong::adaptation::AdapterConfig;
use lifelong::messages::IoSample;
use lifelong::model_file::ModelFile;
use lifelong::models::RecurrentModel;
use lifelong::plant::System;
use lifelong::service::{AdapterCore, ServiceCheckpoint};

/// Samples the corpus cores run before their checkpoints are taken (the window is full by then).
const RUN_SAMPLES: usize = 64;
/// Warm-up of the corpus cores: short, so that their windows fill within the run.
const WARMUP: usize = 20;

/// The checkpoint decoder: the model, the settings of the daemons it emulates, and the run
/// whose next sample a restored core takes.
pub struct Checkpoint {
    model: ModelFile,
    configs: Vec<AdapterConfig>,
    samples: Vec<IoSample>,
}

impl Checkpoint {
    /// The decoder, with the default and the paper's settings.
    pub fn new() -> Self {
        let configs = [AdapterConfig::default(), AdapterConfig::paper()]
            .into_iter()
            .map(|c| AdapterConfig { warmup: WARMUP, ..c })
            .collect();
        let samples = run(System::Reactor2, RUN_SAMPLES + 8).into_iter().map(|(io, _)| io).collect();
        Self { model: lstm(), configs, samples }
    }

    fn core(&self, config: &AdapterConfig) -> AdapterCore {
        AdapterCore::new(&self.model, config.clone()).expect("the corpus settings are valid")
    }
}

impl Target for Checkpoint {
    fn name(&self) -> &'static str {
        "checkpoint"
    }

    fn format(&self) -> Format {
        Format::Json
    }

    fn corpus(&self) -> Vec<Vec<u8>> {
        let mut corpus = Vec::new();
        for config in &self.configs {
            let mut core = self.core(config);
            for (k, sample) in self.samples[..RUN_SAMPLES].iter().enumerate() {
                // A refused sample (none here) would only leave the state as it was.
                let _ = core.handle_sample(sample);
                // Checkpoints before the window fills, at its filling, and after updates.
                if [5, WARMUP + 12, RUN_SAMPLES - 3, RUN_SAMPLES - 1].contains(&k) {
                    corpus.push(serde_json::to_vec(&core.checkpoint()).expect("a checkpoint writes"));
                }
            }
        }
        corpus
    }

    fn check(&self, input: &[u8]) -> Verdict {
        let Ok(text) = std::str::from_utf8(input) else { return Verdict::Refused };
        let Ok(checkpoint) = ServiceCheckpoint::from_json(text) else { return Verdict::Refused };
        // The daemon whose settings the checkpoint names, or the first (which refuses it).
        let config = self.configs.iter().find(|c| **c == checkpoint.config).unwrap_or(&self.configs[0]);
        let mut core = self.core(config);
        if core.restore(&checkpoint).is_err() {
            return Verdict::Refused;
        }
        Verdict::from_invariants(self.invariants(&mut core, &checkpoint))
    }
}

impl Checkpoint {
    fn invariants(&self, core: &mut AdapterCore, checkpoint: &ServiceCheckpoint) -> Result<(), String> {
        let n = self.model.model.n_params();
        let weights_hold = |core: &AdapterCore, when: &str| {
            let theta = core.checkpoint().adapter.theta;
            ensure(theta.len() == n, || format!("{} weights {when}, the model has {n}", theta.len()))?;
            all_finite(&format!("theta {when}"), &theta)
        };
        weights_hold(core, "restored")?;
        // The sample after the checkpoint's last, as the plant would publish it next.
        let seq = checkpoint.adapter.last_seq.map_or(Some(0), |s| s.checked_add(1)).unwrap_or(u64::MAX);
        let index = usize::try_from(seq).unwrap_or(usize::MAX).min(self.samples.len() - 1);
        let next = IoSample { seq, run: checkpoint.run, ..self.samples[index].clone() };
        if let Ok(Some(update)) = core.handle_sample(&next) {
            ensure(update.theta.len() == n, || format!("an update of {} weights", update.theta.len()))?;
            all_finite("published theta", &update.theta)?;
        }
        weights_hold(core, "after a step")
    }
}
