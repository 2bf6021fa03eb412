//! The simulated runs the corpora are made from: the library's own simulator on its benchmark
//! scenarios, so that every valid input holds values a real plant publishes.

use lifelong::messages::{IoSample, Truth};
use lifelong::model_file::ModelFile;
use lifelong::plant::System;
use lifelong::scenario::Scenario;
use lifelong::service::SimCore;

/// The first `samples` samples of `system`'s benchmark run.
pub fn run(system: System, samples: usize) -> Vec<(IoSample, Truth)> {
    let scenario = Scenario::benchmark(system);
    let scenario = Scenario { duration_s: samples as f64 * system.signals().tau, ..scenario };
    SimCore::new(&scenario).take(samples).collect()
}

/// The shipped reactor 2 model files, but the ESN's (1.3 MB: its inputs would cost a thousand
/// times the others').
pub fn model_files() -> Vec<ModelFile> {
    [
        include_str!("../../../models/lstm.json"),
        include_str!("../../../models/gru.json"),
        include_str!("../../../models/nnarx.json"),
    ]
    .into_iter()
    .map(|text| ModelFile::from_json(text).expect("a shipped model file reads"))
    .collect()
}

/// The shipped LSTM, the services' default model.
pub fn lstm() -> ModelFile {
    ModelFile::from_json(include_str!("../../../models/lstm.json")).expect("the shipped LSTM reads")
}
