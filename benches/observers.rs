//! The state estimators' costs: the comparison table of `lifelong observers` on the shipped LSTM
//! and GRU and a random ESN, with the time it took, each LSTM gain design's time and bound, the
//! steady-state Kalman design on large reservoirs, and the extended Kalman filter's time per
//! sample. Run with `cargo bench --bench observers` from the repository.

use lifelong::model_file::ModelFile;
use lifelong::models::{AnyModel, EsnConfig, ModelConfig, RecurrentModel};
use lifelong::observer::{
    compare_estimators, ComparisonConfig, Ekf, KalmanSettings, LstmGainDesign, LstmGateObserver,
    StateEstimator, SteadyStateKalman,
};
use lifelong::rng::Rng;
use std::time::Instant;

fn shipped(path: &str) -> AnyModel {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("run from the repository: {path}: {e}"));
    ModelFile::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}")).model
}

/// An ESN with a random readout, so that its outputs depend on the state.
fn random_esn(units: usize) -> AnyModel {
    let config = EsnConfig { units, ..EsnConfig::default() };
    let mut model = AnyModel::new(ModelConfig::Esn(config), 6, 4, 3).expect("an ESN of this size");
    let mut rng = Rng::new(11);
    let scale = 1.0 / (units as f64).sqrt();
    let theta: Vec<f64> = (0..model.n_params()).map(|_| rng.uniform_in(-scale, scale) * 3.0).collect();
    model.set_params(&theta).expect("finite weights of the right length");
    model
}

/// Piecewise-constant inputs in [-1, 1], a new level every 17 samples.
fn inputs(samples: usize, nu: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::with_capacity(samples * nu);
    let mut level = vec![0.0; nu];
    for k in 0..samples {
        if k % 17 == 0 {
            level.iter_mut().for_each(|v| *v = rng.uniform_in(-1.0, 1.0));
        }
        out.extend_from_slice(&level);
    }
    out
}

/// The extended Kalman filter's mean time per sample over `samples` samples.
fn ekf_per_sample(model: &AnyModel, samples: usize) -> std::time::Duration {
    let mut ekf = Ekf::new(model, &KalmanSettings::default()).expect("an EKF of this model");
    let start = Instant::now();
    for u in inputs(samples, model.n_inputs(), 1).chunks_exact(model.n_inputs()) {
        ekf.update(model, u, &[0.1; 4]);
    }
    start.elapsed() / samples as u32
}

fn main() {
    let lstm = shipped("models/lstm.json");
    let plants = [lstm.clone(), shipped("models/gru.json"), random_esn(100)];
    for p in &plants {
        println!("{} stability residual {:?}", p.family(), p.stability_residual());
    }
    let start = Instant::now();
    let report = compare_estimators(&plants, &ComparisonConfig::default()).expect("the comparison runs");
    println!("{}", report.table());
    println!("comparison took {:?}", start.elapsed());
    for design in [LstmGainDesign::default(), LstmGainDesign::match_kalman()] {
        let start = Instant::now();
        let observer = LstmGateObserver::new(&lstm, &design).expect("a gain for the shipped LSTM");
        println!("{:?} design took {:?}: {:?}", design.method, start.elapsed(), observer.bound());
    }
    for units in [100, 300] {
        let esn = random_esn(units);
        let start = Instant::now();
        let k = SteadyStateKalman::design(&esn, &KalmanSettings::default(), &[0.0; 6])
            .expect("a steady-state gain for the reservoir");
        println!(
            "esn {units}: steady-state design took {:?} ({} iterations)",
            start.elapsed(),
            k.iterations()
        );
        println!("esn {units}: ekf {:?} per sample", ekf_per_sample(&esn, 20));
    }
    println!("lstm: ekf {:?} per sample", ekf_per_sample(&lstm, 1000));
}
