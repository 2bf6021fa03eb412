//! Cross-family tests: derivatives against finite differences, parameter
//! counts, parameter round trips.

use super::init::SplitMix64;
use super::testing::{check_all_derivatives, random_vec};
use super::*;

fn randomise<M: RecurrentModel>(model: &mut M, seed: u64, scale: f64) {
    let mut rng = SplitMix64::new(seed);
    let theta = random_vec(&mut rng, model.n_params(), scale);
    model.set_params(&theta).expect("set params");
}

#[test]
fn lstm_paper_size_has_724_weights() {
    let model = Lstm::new(LstmConfig::default(), 6, 4, 1).expect("lstm");
    assert_eq!(model.n_params(), 724);
    assert_eq!(model.n_states(), 20);
}

#[test]
fn lstm_derivatives_small_random() {
    for seed in 0..3 {
        let mut model = Lstm::new(LstmConfig { hidden: 3 }, 2, 2, seed).expect("lstm");
        randomise(&mut model, seed + 10, 0.9);
        check_all_derivatives(&model, seed + 20);
    }
}

#[test]
fn lstm_derivatives_default_size() {
    let model = Lstm::new(LstmConfig::default(), 6, 4, 5).expect("lstm");
    check_all_derivatives(&model, 6);
}
