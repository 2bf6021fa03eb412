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

#[test]
fn gru_derivatives_small_random() {
    for seed in 0..3 {
        let mut model = Gru::new(GruConfig { hidden: 3 }, 2, 2, seed).expect("gru");
        randomise(&mut model, seed + 10, 0.9);
        check_all_derivatives(&model, seed + 20);
    }
}

#[test]
fn gru_derivatives_default_size() {
    let model = Gru::new(GruConfig::default(), 6, 4, 5).expect("gru");
    assert_eq!(model.n_params(), 554);
    check_all_derivatives(&model, 6);
}

#[test]
fn nnarx_derivatives_small_random() {
    let configs = [
        NnarxConfig {
            lag: 2,
            hidden: vec![4],
        },
        NnarxConfig {
            lag: 3,
            hidden: vec![3, 5],
        },
        NnarxConfig {
            lag: 1,
            hidden: vec![],
        },
    ];
    for (seed, config) in configs.into_iter().enumerate() {
        let seed = seed as u64;
        let mut model = Nnarx::new(config, 2, 2, seed).expect("nnarx");
        randomise(&mut model, seed + 10, 0.7);
        check_all_derivatives(&model, seed + 20);
    }
}

#[test]
fn nnarx_derivatives_default_size() {
    let model = Nnarx::new(NnarxConfig::default(), 6, 4, 5).expect("nnarx");
    assert_eq!(model.n_params(), 1124);
    check_all_derivatives(&model, 6);
}

#[test]
fn nnarx_state_from_history_matches_simulation() {
    let mut model = Nnarx::new(NnarxConfig::default(), 2, 1, 3).expect("nnarx");
    randomise(&mut model, 4, 0.5);
    let mut rng = SplitMix64::new(9);
    let inputs = random_vec(&mut rng, 10 * 2, 1.0);
    let x0 = model.initial_state();
    let sim = model.simulate(&x0, &inputs).expect("simulate");
    // After 10 steps the register holds ŷ_9, ŷ_8, ŷ_7 and u_9, u_8, u_7.
    let state = model
        .state_from_history(&sim.outputs[7..10], &inputs[14..20])
        .expect("history");
    assert_eq!(state, sim.final_state);
    assert!(model
        .state_from_history(&sim.outputs[..2], &inputs[14..20])
        .is_err());
}
