//! The split readout prior: which weights it treats as the readout, its reduction to the
//! scalar prior, what it means for the families without a separate readout, and bad weights.

use super::prior::readout_len;
use super::tests::{identity, lstm, teacher_samples};
use super::*;
use crate::models::{AnyModel, EsnConfig, GruConfig, ModelConfig, NnarxConfig, RecurrentModel};

fn gru(hidden: usize, seed: u64) -> AnyModel {
    AnyModel::new(ModelConfig::Gru(GruConfig { hidden }), 6, 4, seed).unwrap()
}

fn adapter(model: AnyModel, prior: PriorWeighting) -> Result<Adapter, SettingsError> {
    let config = AdapterConfig { horizon: 10, mu: 0.5, prior, warmup: 20, ..AdapterConfig::paper() };
    Adapter::new(model, identity(), config)
}

/// The final states and outputs of `model` with weight `i` moved by 0.1.
fn moved(model: &AnyModel, i: usize, inputs: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut moved = model.clone();
    let mut theta = model.params().to_vec();
    theta[i] += 0.1;
    moved.set_params(&theta).unwrap();
    let run = moved.simulate(&moved.initial_state(), inputs).unwrap();
    (run.final_state, run.outputs)
}

#[test]
fn the_readout_is_the_last_block_of_weights_and_only_maps_the_state_to_the_outputs() {
    for model in [lstm(3, 2), gru(3, 2)] {
        let readout = readout_len(&model).unwrap();
        let inputs: Vec<f64> = (0..60).map(|i| ((i * 37 % 11) as f64 / 5.0) - 1.0).collect();
        let base = model.simulate(&model.initial_state(), &inputs).unwrap();
        let n = model.n_params();
        for i in n - readout..n {
            let (state, outputs) = moved(&model, i, &inputs);
            assert_eq!(state, base.final_state, "{} weight {i} moved the state", model.family());
            assert_ne!(outputs, base.outputs, "{} weight {i} moved no output", model.family());
        }
        let (state, _) = moved(&model, n - readout - 1, &inputs);
        assert_ne!(state, base.final_state, "{}: the weight before the readout is recurrent", model.family());
    }
}

#[test]
fn the_readout_has_its_own_weight_in_the_window_problem() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 60, 4);
    let mut split = adapter(lstm(3, 2), PriorWeighting::SplitReadout { readout_mu: 0.02 }).unwrap();
    for sample in &samples {
        split.push(sample).unwrap();
    }
    let problem = split.last_problem().expect("a window was solved");
    let n = problem.prior_weights.len();
    let readout = readout_len(split.model()).unwrap();
    assert_eq!(readout, 4 * (3 + 1));
    assert!(problem.prior_weights[..n - readout].iter().all(|&w| w == 0.5));
    assert!(problem.prior_weights[n - readout..].iter().all(|&w| w == 0.02));
}

#[test]
fn with_the_readout_weight_at_mu_it_is_the_scalar_prior_bit_for_bit() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 200, 6);
    let updates = |prior: PriorWeighting| -> Vec<(u64, Vec<f64>)> {
        let mut a = adapter(lstm(3, 2), prior).unwrap();
        samples.iter().filter_map(|s| a.push(s).unwrap()).map(|u| (u.version, u.theta)).collect()
    };
    let scalar = updates(PriorWeighting::Scalar);
    assert!(scalar.len() > 10);
    assert_eq!(updates(PriorWeighting::SplitReadout { readout_mu: 0.5 }), scalar);
    assert_ne!(updates(PriorWeighting::SplitReadout { readout_mu: 0.01 }), scalar);
}

#[test]
fn the_esn_is_all_readout_the_nnarx_all_dynamics_and_bad_weights_are_refused() {
    let prior = PriorWeighting::SplitReadout { readout_mu: 0.02 };
    let nnarx = AnyModel::new(ModelConfig::Nnarx(NnarxConfig::default()), 6, 4, 1).unwrap();
    let esn = AnyModel::new(ModelConfig::Esn(EsnConfig::default()), 6, 4, 1).unwrap();
    for (model, weight) in [(nnarx, 0.5), (esn, 0.02)] {
        let family = model.family();
        let teacher = teacher_samples(&model, 80, 3);
        let mut split = adapter(model, prior.clone()).unwrap();
        for sample in &teacher {
            split.push(sample).unwrap();
        }
        let problem = split.last_problem().expect("a window was solved");
        assert!(problem.prior_weights.iter().all(|&w| w == weight), "{family}");
    }
    for readout_mu in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let Err(error) = adapter(gru(3, 1), PriorWeighting::SplitReadout { readout_mu }) else {
            panic!("readout_mu {readout_mu}: accepted")
        };
        assert_eq!(error.setting, "prior.readout_mu", "{readout_mu}: {error}");
    }
}
