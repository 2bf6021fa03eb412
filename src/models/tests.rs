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
        NnarxConfig { lag: 2, hidden: vec![4] },
        NnarxConfig { lag: 3, hidden: vec![3, 5] },
        NnarxConfig { lag: 1, hidden: vec![] },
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
    let state = model.state_from_history(&sim.outputs[7..10], &inputs[14..20]).expect("history");
    assert_eq!(state, sim.final_state);
    assert!(model.state_from_history(&sim.outputs[..2], &inputs[14..20]).is_err());
}

#[test]
fn esn_derivatives_small_random() {
    // Input scale 1 drives the units well into the nonlinearity; leak rates
    // from the plain ESN down to a slow reservoir.
    for (seed, leak_rate) in [1.0, 0.5, 0.12, 0.03].into_iter().enumerate() {
        let seed = seed as u64;
        let config =
            EsnConfig { units: 6, density: 0.5, input_scale: 1.0, leak_rate, ..EsnConfig::default() };
        let mut model = Esn::new(config, 2, 2, seed).expect("esn");
        randomise(&mut model, seed + 10, 0.9);
        check_all_derivatives(&model, seed + 20);
    }
}

#[test]
fn esn_derivatives_default_size() {
    let mut model = Esn::new(EsnConfig::default(), 6, 4, 5).expect("esn");
    assert_eq!(model.n_params(), 1204);
    randomise(&mut model, 7, 0.3);
    check_all_derivatives(&model, 6);
    let plain =
        EsnConfig { units: 50, density: 0.1, input_scale: 1.0, leak_rate: 1.0, ..EsnConfig::default() };
    let mut model = Esn::new(plain, 6, 4, 5).expect("esn");
    randomise(&mut model, 7, 0.3);
    check_all_derivatives(&model, 6);
}

#[test]
fn esn_leak_blends_the_plain_update() {
    let leaky =
        EsnConfig { units: 8, density: 0.5, input_scale: 1.0, leak_rate: 0.3, ..EsnConfig::default() };
    let model = Esn::new(leaky, 2, 1, 1).expect("esn");
    let plain_config = EsnConfig { leak_rate: 1.0, ..leaky };
    let plain =
        Esn::from_parts(plain_config, 2, 1, model.reservoir().clone(), model.params()).expect("plain esn");
    let mut rng = SplitMix64::new(2);
    let x = random_vec(&mut rng, 8, 0.8);
    let u = random_vec(&mut rng, 2, 1.0);
    let (mut a, mut b) = (vec![0.0; 8], vec![0.0; 8]);
    model.step(&x, &u, &mut a);
    plain.step(&x, &u, &mut b);
    for ((ai, bi), xi) in a.iter().zip(&b).zip(&x) {
        assert!((ai - (0.7 * xi + 0.3 * bi)).abs() < 1e-15);
    }
}

#[test]
fn esn_reservoir_is_scaled_and_ridge_recovers_readout() {
    for leak_rate in [1.0, 0.2] {
        let config =
            EsnConfig { units: 20, density: 0.2, input_scale: 1.0, leak_rate, ..EsnConfig::default() };
        let mut truth = Esn::new(config, 2, 2, 3).expect("esn");
        // α (‖W_x‖₂ − 1) with ‖W_x‖₂ = 0.9.
        let residual = truth.stability_residual().expect("residual");
        assert!((residual - leak_rate * (0.9 - 1.0)).abs() < 1e-9, "{leak_rate}: {residual}");
        randomise(&mut truth, 4, 0.5);
        let mut rng = SplitMix64::new(5);
        let x0 = truth.initial_state();
        let data: Vec<(Vec<f64>, Vec<f64>)> = (0..3)
            .map(|_| {
                let inputs = random_vec(&mut rng, 200 * 2, 1.0);
                let targets = truth.simulate(&x0, &inputs).expect("simulate").outputs;
                (inputs, targets)
            })
            .collect();
        let sequences: Vec<SequenceData<'_>> =
            data.iter().map(|(inputs, targets)| SequenceData { x0: &x0, inputs, targets }).collect();
        let mut fitted = Esn::new(config, 2, 2, 3).expect("esn");
        fitted.fit_readout_ridge(&sequences, 10, 1e-10).expect("ridge fit");
        let err = fitted.params().iter().zip(truth.params()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 1e-4, "{leak_rate}: readout error {err}");
        assert!(fitted.fit_readout_ridge(&sequences, 10, -1.0).is_err());
        assert!(fitted.fit_readout_ridge(&sequences, 200, 1.0).is_err());
    }
    let default = Esn::new(EsnConfig::default(), 6, 4, 1).expect("esn");
    let residual = default.stability_residual().expect("residual");
    assert!((residual - EsnConfig::default().leak_rate * (0.9 - 1.0)).abs() < 1e-9);
}

#[test]
fn esn_leak_rate_is_checked() {
    for leak_rate in [0.0, -0.1, 1.5, f64::NAN] {
        let config = EsnConfig { leak_rate, ..EsnConfig::default() };
        assert!(matches!(Esn::new(config, 6, 4, 1), Err(ModelError::InvalidConfig(_))), "{leak_rate}");
    }
}

#[test]
fn esn_files_without_a_leak_rate_load_as_plain_reservoirs() {
    let config = EsnConfig { units: 10, leak_rate: 1.0, ..EsnConfig::default() };
    let model = AnyModel::from(Esn::new(config, 6, 4, 2).expect("esn"));
    let mut value: serde_json::Value = serde_json::from_str(&model.to_json().expect("json")).expect("value");
    let removed = value["config"].as_object_mut().expect("config").remove("leak_rate");
    assert_eq!(removed, Some(serde_json::Value::from(1.0)));
    let back = AnyModel::from_json(&value.to_string()).expect("old file");
    assert_eq!(back, model);
}

fn all_default_models(seed: u64) -> Vec<AnyModel> {
    [Family::Lstm, Family::Gru, Family::Nnarx, Family::Esn]
        .into_iter()
        .map(|f| AnyModel::new(ModelConfig::default_for(f), 6, 4, seed).expect("model"))
        .collect()
}

#[test]
fn default_parameter_counts() {
    let counts: Vec<(Family, usize, usize)> =
        all_default_models(1).iter().map(|m| (m.family(), m.n_params(), m.n_states())).collect();
    assert_eq!(
        counts,
        vec![
            (Family::Lstm, 724, 20),
            (Family::Gru, 554, 10),
            (Family::Nnarx, 1124, 30),
            (Family::Esn, 1204, 300),
        ]
    );
}

#[test]
fn seeded_construction_is_deterministic() {
    assert_eq!(all_default_models(42), all_default_models(42));
    assert_ne!(all_default_models(42), all_default_models(43));
}

#[test]
fn set_params_round_trip_and_rejection() {
    for mut model in all_default_models(2) {
        let mut rng = SplitMix64::new(3);
        let theta = random_vec(&mut rng, model.n_params(), 0.5);
        model.set_params(&theta).expect("set params");
        assert_eq!(model.params(), &theta[..]);
        let before = model.clone();
        assert!(matches!(model.set_params(&theta[1..]), Err(ModelError::DimensionMismatch { .. })));
        let mut bad = theta.clone();
        bad[5] = f64::NAN;
        assert!(matches!(model.set_params(&bad), Err(ModelError::NonFinite { index: 5, .. })));
        assert_eq!(model, before, "refused update must leave the model unchanged");
    }
}

#[test]
fn serde_round_trip_is_exact() {
    for mut model in all_default_models(4) {
        let mut rng = SplitMix64::new(5);
        let theta = random_vec(&mut rng, model.n_params(), 0.5);
        model.set_params(&theta).expect("set params");
        let text = model.to_json().expect("to json");
        let value: serde_json::Value = serde_json::from_str(&text).expect("json");
        assert_eq!(value["family"], model.family().name());
        assert_eq!(value.get("fixed").is_some(), model.family() == Family::Esn);
        let back = AnyModel::from_json(&text).expect("from json");
        assert_eq!(back, model);
    }
}

#[test]
fn corrupted_models_are_rejected() {
    let mut models = all_default_models(6);
    let esn = models.pop().expect("esn");
    let lstm = models.remove(0);
    let lstm_value: serde_json::Value = serde_json::from_str(&lstm.to_json().expect("json")).expect("value");
    let esn_value: serde_json::Value = serde_json::from_str(&esn.to_json().expect("json")).expect("value");
    let corrupt = |base: &serde_json::Value, f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = base.clone();
        f(&mut v);
        AnyModel::from_json(&v.to_string())
    };
    let cases: Vec<Result<AnyModel, ModelError>> = vec![
        corrupt(&lstm_value, &|v| {
            v["theta"].as_array_mut().expect("array").pop();
        }),
        corrupt(&lstm_value, &|v| v["theta"][3] = serde_json::Value::Null),
        corrupt(&lstm_value, &|v| v["theta"][3] = "x".into()),
        corrupt(&lstm_value, &|v| v["config"]["hidden"] = 11.into()),
        corrupt(&lstm_value, &|v| v["config"]["hidden"] = 0.into()),
        corrupt(&lstm_value, &|v| v["config"]["hidden"] = (-1).into()),
        corrupt(&lstm_value, &|v| v["config"]["hidden"] = (1u64 << 40).into()),
        corrupt(&lstm_value, &|v| v["config"]["units"] = 3.into()),
        corrupt(&lstm_value, &|v| v["family"] = "transformer".into()),
        corrupt(&lstm_value, &|v| v["n_inputs"] = 7.into()),
        corrupt(&lstm_value, &|v| v["fixed"] = esn_value["fixed"].clone()),
        corrupt(&esn_value, &|v| {
            v.as_object_mut().expect("object").remove("fixed");
        }),
        corrupt(&esn_value, &|v| {
            v["fixed"]["w_x"].as_array_mut().expect("array").pop();
        }),
        AnyModel::from_json(&esn_value.to_string().replacen("\"bias\":[", "\"bias\":[1e999,", 1)),
        corrupt(&esn_value, &|v| v["config"]["density"] = 0.0.into()),
        corrupt(&esn_value, &|v| v["config"]["leak_rate"] = 0.0.into()),
        corrupt(&esn_value, &|v| v["config"]["leak_rate"] = 1.5.into()),
        AnyModel::from_json("{\"family\": \"lstm\""),
        AnyModel::from_json(""),
    ];
    for (i, case) in cases.into_iter().enumerate() {
        assert!(matches!(case, Err(ModelError::InvalidFormat(_))), "case {i} accepted: {case:?}");
    }
    // Values that JSON cannot carry are still refused on the typed path.
    let mut raw = SerializedModel::from(esn);
    if let Some(fixed) = raw.fixed.as_mut() {
        fixed.bias[0] = f64::INFINITY;
    }
    assert!(matches!(AnyModel::try_from(raw), Err(ModelError::NonFinite { .. })));
}

#[test]
fn models_work_as_trait_objects() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<AnyModel>();
    assert_send_sync::<Workspace>();
    let models: Vec<Box<dyn RecurrentModel>> =
        all_default_models(8).into_iter().map(|m| Box::new(m) as Box<dyn RecurrentModel>).collect();
    let mut rng = SplitMix64::new(9);
    let inputs = random_vec(&mut rng, 5 * 6, 1.0);
    for m in &models {
        let sim = m.simulate(&m.initial_state(), &inputs).expect("simulate");
        assert_eq!(sim.outputs.len(), 5 * 4);
        assert_eq!(sim.final_state.len(), m.n_states());
        assert!(sim.outputs.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn bad_sequences_are_errors() {
    for model in all_default_models(10) {
        let x0 = model.initial_state();
        let inputs = vec![0.1; 8 * 6];
        let targets = vec![0.0; 8 * 4];
        assert!(model.simulate(&x0[1..], &inputs).is_err());
        assert!(model.simulate(&x0, &inputs[1..]).is_err());
        assert!(model.simulate(&x0, &[]).is_err());
        let mut nan_inputs = inputs.clone();
        nan_inputs[3] = f64::NAN;
        assert!(model.simulate(&x0, &nan_inputs).is_err());
        assert!(model.loss_and_gradient(&x0, &inputs, &targets[1..], 0).is_err());
        assert!(matches!(
            model.loss_and_gradient(&x0, &inputs, &targets, 8),
            Err(ModelError::SequenceTooShort { .. })
        ));
        let mut grad = vec![0.0; model.n_params() - 1];
        assert!(model
            .loss_and_gradient_in(&mut Workspace::new(), &x0, &inputs, &targets, 0, &mut grad)
            .is_err());
        assert!(model.window_jacobian(&x0, &inputs[..5]).is_err());
        assert!(model.state_jacobians(&x0, &inputs[..5]).is_err());
    }
}

#[test]
fn stability_residuals_at_zero_weights() {
    let expected = [(Family::Lstm, -0.5), (Family::Gru, -1.0), (Family::Nnarx, -1.0 / 3f64.sqrt())];
    for (family, value) in expected {
        let mut model = AnyModel::new(ModelConfig::default_for(family), 6, 4, 1).expect("model");
        model.set_params(&vec![0.0; model.n_params()]).expect("zeros");
        let r = model.stability_residual().expect("residual");
        assert!((r - value).abs() < 1e-12, "{family}: {r}");
        // Large weights break the sufficient conditions.
        model.set_params(&vec![3.0; model.n_params()]).expect("large");
        assert!(model.stability_residual().expect("residual") > 0.0);
    }
}
