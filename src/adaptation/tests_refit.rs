//! The memory of recent samples and its refit: the memory keeps the last samples in order, the
//! refit's stretches end at the memory's end, a refit lowers its objective and keeps the
//! weights it is told to keep, the settings are checked, and an adapter with a memory
//! survives a checkpoint bit for bit.

use super::refit::{refit, RecentMemory};
use super::tests::{identity, lstm, teacher_samples};
use super::*;
use crate::models::{AnyModel, EsnConfig, GruConfig, ModelConfig, RecurrentModel};

const REFIT: RefitSettings = RefitSettings {
    memory: 120,
    every: 3,
    segment: 60,
    washout: 20,
    mu: 1e-6,
    iterations: 30,
    part: RefitPart::All,
};

fn sample_pairs(samples: &[Sample]) -> Vec<(Vec<f64>, Vec<f64>)> {
    samples.iter().map(|s| (s.u.clone(), s.y.clone())).collect()
}

#[test]
fn the_memory_keeps_the_last_samples_in_order() {
    let mut memory = RecentMemory::new(5);
    let pairs: Vec<(Vec<f64>, Vec<f64>)> =
        (0..8).map(|k| (vec![k as f64, -(k as f64)], vec![10.0 * k as f64])).collect();
    memory.extend(&pairs[..3]);
    assert_eq!(memory.len(), 3);
    memory.extend(&pairs[3..]);
    assert_eq!(memory.len(), 5);
    let (inputs, outputs) = memory.flat();
    assert_eq!(inputs, vec![3.0, -3.0, 4.0, -4.0, 5.0, -5.0, 6.0, -6.0, 7.0, -7.0]);
    assert_eq!(outputs, vec![30.0, 40.0, 50.0, 60.0, 70.0]);
    memory.clear();
    assert_eq!(memory.len(), 0);
}

#[test]
fn a_refit_lowers_its_objective_and_keeps_the_weights_it_is_told_to_keep() {
    let plant = lstm(3, 1);
    let start = lstm(3, 2);
    let mut memory = RecentMemory::new(REFIT.memory);
    memory.extend(&sample_pairs(&teacher_samples(&plant, 150, 4)));
    assert_eq!(memory.len(), REFIT.memory);
    for part in [RefitPart::All, RefitPart::NotRecurrent] {
        let mut model = start.clone();
        let found =
            refit(&mut model, &memory, &RefitSettings { part, ..REFIT }, start.params()).expect("a refit");
        assert!(
            found.loss_after < 0.5 * found.loss_before,
            "{part:?}: {} -> {}",
            found.loss_before,
            found.loss_after
        );
        assert_eq!(model.params(), start.params(), "the model is left holding the start");
        let kept = model.recurrent_ranges().expect("the LSTM has recurrent matrices");
        let moved = |range: &std::ops::Range<usize>| {
            found.theta[range.clone()].iter().zip(&start.params()[range.clone()]).any(|(a, b)| a != b)
        };
        assert_eq!(kept.iter().any(moved), part == RefitPart::All, "{part:?}");
        // The state handed back is the refit weights' at the end of the memory.
        let mut refitted = start.clone();
        refitted.set_params(&found.theta).unwrap();
        let (inputs, _) = memory.flat();
        let end = refitted.simulate(&refitted.initial_state(), &inputs).unwrap().final_state;
        assert_eq!(found.state, end);
    }
    // Less than one stretch: no refit.
    let mut short = RecentMemory::new(REFIT.memory);
    short.extend(&sample_pairs(&teacher_samples(&plant, REFIT.segment - 1, 4)));
    assert!(refit(&mut start.clone(), &short, &REFIT, start.params()).is_none());
}

#[test]
fn refit_settings_are_checked() {
    let with = |refit: RefitSettings, probation: bool| {
        let config = AdapterConfig { refit: Some(refit), ..AdapterConfig::default() };
        let config = if probation { config } else { AdapterConfig { probation: None, ..config } };
        config.validate()
    };
    assert!(with(REFIT, true).is_ok());
    assert_eq!(with(REFIT, false).unwrap_err().setting, "refit");
    assert_eq!(with(RefitSettings { washout: 60, ..REFIT }, true).unwrap_err().setting, "refit.segment");
    assert_eq!(with(RefitSettings { washout: 0, ..REFIT }, true).unwrap_err().setting, "refit.segment");
    assert_eq!(with(RefitSettings { memory: 59, ..REFIT }, true).unwrap_err().setting, "refit.memory");
    assert_eq!(with(RefitSettings { every: 0, ..REFIT }, true).unwrap_err().setting, "refit.every");
    assert_eq!(with(RefitSettings { mu: f64::NAN, ..REFIT }, true).unwrap_err().setting, "refit.mu");
    let text = "[refit]\nmemory = 120\nevery = 3\nsegment = 60\nwashout = 20\nmu = 1e-6\niterations = 30\npart = \"not_recurrent\"\n";
    let parsed: AdapterConfig = toml::from_str(text).unwrap();
    assert_eq!(parsed.refit, Some(RefitSettings { part: RefitPart::NotRecurrent, ..REFIT }));
    assert!(toml::from_str::<AdapterConfig>("[refit]\nmemory = 1\n").is_err());
}

/// What an update publishes: its version, whether it is in force, the weights in force and the
/// candidate.
type Published = (u64, bool, Vec<f64>, Option<Vec<f64>>);

#[test]
fn an_adapter_with_a_memory_survives_a_checkpoint_bit_for_bit() {
    let plant = lstm(3, 1);
    let samples = teacher_samples(&plant, 500, 9);
    let make = || {
        let config =
            AdapterConfig { horizon: 10, warmup: 20, refit: Some(REFIT), ..AdapterConfig::default() };
        Adapter::new(lstm(3, 2), identity(), config).unwrap()
    };
    let run = |adapter: &mut Adapter, samples: &[Sample]| -> Vec<Published> {
        let updates = samples.iter().filter_map(|s| adapter.push(s).unwrap());
        updates.map(|u| (u.version, u.accepted, u.theta, u.candidate)).collect()
    };
    let mut whole = make();
    let expected = run(&mut whole, &samples);
    let record = whole.refits();
    assert!(record.runs >= 5, "{} refits", record.runs);
    let [before, after] = record.last_loss.expect("the last refit found better weights");
    assert!(after < before);
    let mut first = make();
    let mut got = run(&mut first, &samples[..333]);
    let checkpoint = first.checkpoint();
    let memory = checkpoint.memory.as_ref().expect("the memory is checkpointed");
    assert_eq!(memory.inputs.len(), REFIT.memory * 6);
    let text = serde_json::to_string(&checkpoint).unwrap();
    let mut resumed = make();
    resumed.restore(&serde_json::from_str(&text).unwrap()).unwrap();
    got.extend(run(&mut resumed, &samples[333..]));
    assert_eq!(got, expected);
    // Without the memory the checkpoint does not fit, nor with it an adapter without a refit.
    assert!(make().restore(&AdapterCheckpoint { memory: None, ..checkpoint.clone() }).is_err());
    assert!(Adapter::new(lstm(3, 2), identity(), AdapterConfig::default())
        .unwrap()
        .restore(&checkpoint)
        .is_err());
    let mut bad = checkpoint.clone();
    bad.memory.as_mut().unwrap().outputs.pop();
    assert!(make().restore(&bad).unwrap_err().to_string().contains("memory"));
}

/// The model `base` on the inputs `a ⊙ u + b`, its outputs taken `c ⊙ y + d`.
fn corrected_outputs(base: &AnyModel, inputs: &[f64], z: &[f64]) -> Vec<f64> {
    let (nu, ny) = (base.n_inputs(), base.n_outputs());
    let moved: Vec<f64> = inputs
        .chunks(nu)
        .flat_map(|u| {
            u.iter().enumerate().map(|(j, v)| (1.0 + z[2 * j]) * v + z[2 * j + 1]).collect::<Vec<_>>()
        })
        .collect();
    let y = base.simulate(&base.initial_state(), &moved).unwrap().outputs;
    let o = 2 * nu;
    y.chunks(ny)
        .flat_map(|y| {
            y.iter().enumerate().map(|(i, v)| (1.0 + z[o + 2 * i]) * v + z[o + 2 * i + 1]).collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn the_affine_directions_are_the_model_on_corrected_inputs_and_outputs() {
    let gru = AnyModel::new(ModelConfig::Gru(GruConfig { hidden: 4 }), 6, 4, 3).unwrap();
    for base in [lstm(4, 3), gru] {
        let directions = base.affine_directions().expect("a gated family");
        assert_eq!(directions.len(), 2 * (6 + 4));
        let z: Vec<f64> = (0..directions.len()).map(|k| 0.05 * ((k as f64 * 1.7).sin())).collect();
        let mut theta = base.params().to_vec();
        for (zk, d) in z.iter().zip(&directions) {
            theta.iter_mut().zip(d).for_each(|(t, p)| *t += zk * p);
        }
        let mut moved = base.clone();
        moved.set_params(&theta).unwrap();
        let inputs: Vec<f64> = teacher_samples(&base, 80, 2).iter().flat_map(|s| s.u.clone()).collect();
        let got = moved.simulate(&moved.initial_state(), &inputs).unwrap().outputs;
        let want = corrected_outputs(&base, &inputs, &z);
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "{:?}: {worst}", base.family());
    }
    assert!(AnyModel::new(ModelConfig::Esn(EsnConfig::default()), 6, 4, 1)
        .unwrap()
        .affine_directions()
        .is_none());
}

#[test]
fn an_affine_refit_finds_an_input_that_acts_less() {
    let model = lstm(3, 2);
    // The plant: the model with its first input acting at 80 % and its second output offset.
    let mut z = vec![0.0; 2 * (6 + 4)];
    z[0] = -0.2;
    z[2 * 6 + 3] = 0.1;
    let samples = teacher_samples(&model, 200, 8);
    let inputs: Vec<f64> = samples.iter().flat_map(|s| s.u.clone()).collect();
    let outputs = corrected_outputs(&model, &inputs, &z);
    let pairs: Vec<(Vec<f64>, Vec<f64>)> =
        inputs.chunks(6).zip(outputs.chunks(4)).map(|(u, y)| (u.to_vec(), y.to_vec())).collect();
    let mut memory = RecentMemory::new(200);
    memory.extend(&pairs);
    let settings = RefitSettings {
        memory: 200,
        segment: 100,
        mu: 0.0,
        iterations: 100,
        part: RefitPart::Affine,
        ..REFIT
    };
    let found = refit(&mut model.clone(), &memory, &settings, model.params()).expect("a refit");
    assert!(found.loss_after < 1e-4 * found.loss_before, "{} -> {}", found.loss_before, found.loss_after);
}
