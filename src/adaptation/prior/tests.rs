//! Every prior form carries its state through a checkpoint, and no form takes another's.

use crate::adaptation::tests::{identity, lstm, teacher_samples};
use crate::adaptation::{Adapter, AdapterCheckpoint, AdapterConfig, PriorWeighting, Sample};
use crate::models::{AnyModel, EsnConfig, ModelConfig, RecurrentModel};

/// A prior form's name, its settings and a model it fits.
type Form = (&'static str, PriorWeighting, fn() -> AnyModel);

/// Each prior form with a model it fits.
fn forms() -> Vec<Form> {
    let esn =
        || AnyModel::new(ModelConfig::Esn(EsnConfig { units: 20, ..EsnConfig::default() }), 6, 4, 2).unwrap();
    let arrival = PriorWeighting::ArrivalCost {
        forgetting: 0.99,
        process_noise: 1e-6,
        relaxation: 0.01,
        readout_scale: 10.0,
    };
    vec![
        ("scalar", PriorWeighting::Scalar, || lstm(3, 2)),
        ("split readout", PriorWeighting::SplitReadout { readout_mu: 0.01 }, || lstm(3, 2)),
        ("curvature", PriorWeighting::Curvature { strength: 1.0, decay: 0.9 }, || lstm(3, 2)),
        ("information", PriorWeighting::Information { decay: 0.95 }, esn),
        ("scalar on the ESN", PriorWeighting::Scalar, esn),
        ("arrival cost", arrival, || lstm(3, 2)),
    ]
}

fn adapter(prior: PriorWeighting, model: AnyModel) -> Adapter {
    let config = AdapterConfig { horizon: 10, mu: 0.1, warmup: 20, prior, ..AdapterConfig::paper() };
    Adapter::new(model, identity(), config).unwrap()
}

fn thetas<'a>(a: &'a mut Adapter, samples: &'a [Sample]) -> impl Iterator<Item = (u64, Vec<f64>)> + 'a {
    samples.iter().filter_map(|s| a.push(s).unwrap()).map(|u| (u.version, u.theta))
}

#[test]
fn every_prior_resumes_from_its_checkpoint_bit_for_bit() {
    let samples = teacher_samples(&lstm(3, 1), 400, 5);
    for (name, prior, model) in forms() {
        let expected: Vec<_> = thetas(&mut adapter(prior.clone(), model()), &samples).collect();
        let mut first = adapter(prior.clone(), model());
        let mut got: Vec<_> = thetas(&mut first, &samples[..233]).collect();
        let text = serde_json::to_string(&first.checkpoint()).unwrap();
        let mut resumed = adapter(prior.clone(), model());
        resumed.restore(&serde_json::from_str(&text).unwrap()).unwrap();
        got.extend(thetas(&mut resumed, &samples[233..]));
        assert!(expected.len() >= 30, "{name}: {} updates", expected.len());
        assert_eq!(got, expected, "{name}");
    }
}

#[test]
fn a_prior_refuses_the_state_of_another() {
    let samples = teacher_samples(&lstm(3, 1), 200, 5);
    let checkpoints: Vec<(&str, AdapterCheckpoint)> = forms()
        .into_iter()
        .map(|(name, prior, model)| {
            let mut a = adapter(prior.clone(), model());
            thetas(&mut a, &samples).for_each(drop);
            (name, a.checkpoint())
        })
        .collect();
    let stateful = ["curvature", "information", "arrival cost"];
    for (name, prior, model) in forms() {
        for (other, checkpoint) in &checkpoints {
            let fits_model = checkpoint.theta.len() == model().n_params();
            if name == *other || !fits_model || !stateful.contains(other) {
                continue;
            }
            let mut a = adapter(prior.clone(), model());
            let before = a.checkpoint();
            assert!(a.restore(checkpoint).is_err(), "{name} took the state of {other}");
            assert_eq!(a.checkpoint(), before, "{name} changed by a refused checkpoint");
        }
    }
}

#[test]
fn a_refused_prior_state_names_its_field() {
    let samples = teacher_samples(&lstm(3, 1), 200, 5);
    let arrival = forms().into_iter().find(|(name, ..)| *name == "arrival cost").unwrap().1;
    let mut a = adapter(arrival, lstm(3, 2));
    thetas(&mut a, &samples).for_each(drop);
    let mut missing = a.checkpoint();
    missing.arrival_covariance = None;
    let error = a.restore(&missing).unwrap_err().to_string();
    assert!(error.contains("arrival_covariance is missing"), "{error}");
    let mut short = a.checkpoint();
    short.arrival_covariance.as_mut().unwrap().pop();
    let error = a.restore(&short).unwrap_err().to_string();
    assert!(error.contains("arrival_covariance has"), "{error}");
}
