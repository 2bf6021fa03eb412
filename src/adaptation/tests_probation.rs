//! Probation in the adapter: the line follows a changed plant and a version of it goes into
//! force, a right model on noisy samples stays in force, the settings are checked, and the
//! line and trials survive a checkpoint bit for bit.

use super::tests::{identity, lstm, teacher_samples};
use super::*;
use crate::models::{AnyModel, RecurrentModel};
use crate::rng::Rng;

const PROBATION: ProbationSettings = ProbationSettings {
    windows: 5,
    every: 1,
    significance: 2.0,
    dead_zone: 0.0,
    relative_gain: 0.0,
    prior_floor: 1.0,
    zone_memory: 0.0,
    zone_close: 1.0,
};

fn on_probation(model: AnyModel, settings: ProbationSettings) -> Adapter {
    let config = AdapterConfig {
        horizon: 10,
        mu: 0.01,
        warmup: 20,
        probation: Some(settings),
        ..AdapterConfig::paper()
    };
    Adapter::new(model, identity(), config).unwrap()
}

fn updates(adapter: &mut Adapter, samples: &[Sample]) -> Vec<Update> {
    samples.iter().filter_map(|s| adapter.push(s).unwrap()).collect()
}

/// The squared error of `theta` (weights of `model`'s shape) on a run of `plant` that no window
/// saw.
fn fresh_error(plant: &AnyModel, model: &AnyModel, theta: &[f64]) -> f64 {
    let fresh = teacher_samples(plant, 300, 55);
    let inputs: Vec<f64> = fresh.iter().flat_map(|s| s.u.iter().copied()).collect();
    let mut model = model.clone();
    model.set_params(theta).unwrap();
    let predicted = model.simulate(&model.initial_state(), &inputs).unwrap().outputs;
    fresh.iter().flat_map(|s| s.y.iter().copied()).zip(predicted).map(|(y, p)| (y - p).powi(2)).sum()
}

#[test]
fn a_version_of_the_line_that_predicts_a_changed_plant_better_goes_into_force() {
    let plant = lstm(3, 1);
    let start = lstm(3, 2);
    let mut adapter = on_probation(start.clone(), PROBATION);
    let kept = updates(&mut adapter, &teacher_samples(&plant, 600, 5));
    let accepted = kept.iter().filter(|u| u.accepted).count();
    assert!(accepted >= 5, "{accepted} of {} in force", kept.len());
    // Between two updates in force the line is published as the candidate.
    assert!(kept.iter().all(|u| u.accepted != u.candidate.is_some()));
    assert_eq!(adapter.counters().gated, (kept.len() - accepted) as u64);
    let last = kept.last().unwrap();
    assert!(fresh_error(&plant, &start, &last.theta) < 0.5 * fresh_error(&plant, &start, start.params()));
}

#[test]
fn a_right_model_on_noisy_samples_stays_in_force() {
    let plant = lstm(3, 1);
    let mut rng = Rng::new(9);
    let mut noisy = teacher_samples(&plant, 600, 6);
    for s in &mut noisy {
        s.y.iter_mut().for_each(|y| *y += 0.02 * rng.normal());
    }
    let mut free = Adapter::new(
        plant.clone(),
        identity(),
        AdapterConfig { horizon: 10, mu: 0.01, warmup: 20, ..AdapterConfig::paper() },
    )
    .unwrap();
    let mut kept = on_probation(plant.clone(), PROBATION);
    let (free, kept) = (updates(&mut free, &noisy), updates(&mut kept, &noisy));
    let error = |u: &Update| fresh_error(&plant, &plant, &u.theta);
    let (wandered, held) = (error(free.last().unwrap()), error(kept.last().unwrap()));
    assert!(wandered > 0.0, "without probation the noise is fitted");
    assert!(held < 0.2 * wandered, "probation ends at {held}, the free adapter at {wandered}");
}

#[test]
fn probation_settings_are_checked() {
    let refused = |probation, gate| {
        AdapterConfig { probation: Some(probation), gate, ..AdapterConfig::default() }.validate()
    };
    assert!(refused(PROBATION, Some(GateSettings::recent(10))).unwrap_err().reason.contains("gate = false"));
    assert!(refused(ProbationSettings { windows: 1, ..PROBATION }, None).is_err());
    assert!(refused(ProbationSettings { every: 0, ..PROBATION }, None).is_err());
    assert!(refused(ProbationSettings { significance: f64::NAN, ..PROBATION }, None).is_err());
    for floor in [0.0, 1.5, f64::NAN] {
        let error = refused(ProbationSettings { prior_floor: floor, ..PROBATION }, None).unwrap_err();
        assert_eq!(error.setting, "probation.prior_floor");
    }
    for memory in [-0.1, 1.0, f64::NAN] {
        let error = refused(ProbationSettings { zone_memory: memory, ..PROBATION }, None).unwrap_err();
        assert_eq!(error.setting, "probation.zone_memory");
    }
    assert!(refused(ProbationSettings { zone_memory: 0.9, ..PROBATION }, None).is_ok());
    for close in [-0.1, 1.1, f64::NAN] {
        let error = refused(ProbationSettings { zone_close: close, ..PROBATION }, None).unwrap_err();
        assert_eq!(error.setting, "probation.zone_close");
    }
    assert!(refused(ProbationSettings { zone_close: 0.0, ..PROBATION }, None).is_ok());
    for gain in [-0.1, f64::NAN] {
        let error = refused(ProbationSettings { relative_gain: gain, ..PROBATION }, None).unwrap_err();
        assert_eq!(error.setting, "probation.relative_gain");
    }
    assert!(refused(PROBATION, None).is_ok());
}

/// What an update publishes: its version, whether it is in force, the weights in force and the
/// candidate.
type Published = (u64, bool, Vec<f64>, Option<Vec<f64>>);

#[test]
fn the_line_and_the_trials_survive_a_checkpoint_bit_for_bit() {
    let plant = lstm(3, 1);
    let samples = teacher_samples(&plant, 500, 9);
    // A narrow dead zone with a memory and a hysteresis, so that its running cost and its
    // being open are checkpointed too.
    let settings = ProbationSettings {
        windows: 4,
        every: 2,
        significance: 1.0,
        dead_zone: 1.0,
        relative_gain: 0.0,
        prior_floor: 1.0,
        zone_memory: 0.5,
        zone_close: 0.5,
    };
    let make = || on_probation(lstm(3, 2), settings).with_model_error(1e-9);
    let run = |adapter: &mut Adapter, samples: &[Sample]| -> Vec<Published> {
        updates(adapter, samples).into_iter().map(|u| (u.version, u.accepted, u.theta, u.candidate)).collect()
    };
    let expected = run(&mut make(), &samples);
    let mut first = make();
    let mut got = run(&mut first, &samples[..333]);
    let checkpoint = first.checkpoint();
    let state = checkpoint.probation.as_ref().expect("probation's state is checkpointed");
    assert!(!state.trials.is_empty() && state.line_state.is_some() && state.zone_cost.is_some());
    assert!(state.zone_open, "the changed plant holds the zone open");
    let text = serde_json::to_string(&checkpoint).unwrap();
    let mut resumed = make();
    resumed.restore(&serde_json::from_str(&text).unwrap()).unwrap();
    got.extend(run(&mut resumed, &samples[333..]));
    assert_eq!(got, expected);
    // Without probation's state the checkpoint does not fit, nor with it an adapter without
    // probation; a trial of the wrong size is named.
    assert!(make().restore(&AdapterCheckpoint { probation: None, ..checkpoint.clone() }).is_err());
    let plain = Adapter::new(lstm(3, 2), identity(), AdapterConfig::paper()).unwrap();
    let mut plain = plain;
    assert!(plain.restore(&checkpoint).is_err());
    let mut bad = checkpoint.clone();
    bad.probation.as_mut().unwrap().trials[0].theta.pop();
    assert!(make().restore(&bad).unwrap_err().to_string().contains("trials"));
    let mut bad = checkpoint.clone();
    bad.probation.as_mut().unwrap().zone_cost = Some(-1.0);
    assert!(make().restore(&bad).unwrap_err().to_string().contains("running cost"));
    // A trial scored on more windows than the weights in force would be compared with costs
    // that are not there.
    let mut bad = checkpoint;
    let state = bad.probation.as_mut().unwrap();
    state.trials.iter_mut().for_each(|t| t.costs = vec![1.0; 2]);
    state.in_force_costs = vec![1.0];
    assert!(make().restore(&bad).unwrap_err().to_string().contains("costs"));
}

#[test]
fn within_the_dead_zone_no_trial_goes_into_force() {
    let plant = lstm(3, 1);
    let samples = teacher_samples(&plant, 600, 5);
    let zoned = ProbationSettings { dead_zone: 1e9, ..PROBATION };
    let mut wide = on_probation(lstm(3, 2), zoned).with_model_error(1e-6);
    assert!(updates(&mut wide, &samples).iter().all(|u| !u.accepted));
    assert_eq!(wide.theta(), lstm(3, 2).params());
    // A zone far below the changed plant's error lets it through.
    let narrow = ProbationSettings { dead_zone: 1.0, ..PROBATION };
    let mut moved = on_probation(lstm(3, 2), narrow).with_model_error(1e-9);
    assert!(updates(&mut moved, &samples).iter().filter(|u| u.accepted).count() >= 5);
    // Without the model's own error the zone has no unit, and probation is the plain one.
    let verdicts = |adapter: &mut Adapter| -> Vec<(bool, Vec<f64>)> {
        updates(adapter, &samples).into_iter().map(|u| (u.accepted, u.theta)).collect()
    };
    assert_eq!(
        verdicts(&mut on_probation(lstm(3, 2), zoned)),
        verdicts(&mut on_probation(lstm(3, 2), PROBATION))
    );
}

#[test]
fn the_shipped_probation_settings_read_as_they_were_measured() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/settings");
    for (file, windows, mu, dead_zone, relative_gain, prior_floor, zone_memory, zone_close) in [
        ("probation-reactor2.toml", 3, 10.0, 5.0, 0.0, 0.1, 0.0, 1.0),
        ("probation-quadtank.toml", 3, 1.0, 3.0, 0.0, 1.0, 0.0, 1.0),
        ("probation-zone-memory.toml", 3, 10.0, 8.0, 0.0, 0.1, 0.9, 1.0),
        ("probation-zone-hysteresis.toml", 3, 10.0, 10.0, 0.0, 0.1, 0.9, 0.25),
        ("probation-two-window-trials.toml", 2, 10.0, 10.0, 0.0, 0.1, 0.9, 0.25),
        ("probation-relative-gain.toml", 2, 10.0, 10.0, 0.1, 0.1, 0.9, 0.25),
    ] {
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        let config: AdapterConfig = toml::from_str(&text).unwrap();
        config.validate().unwrap();
        let expected = ProbationSettings {
            windows,
            every: 1,
            significance: 2.0,
            dead_zone,
            relative_gain,
            prior_floor,
            zone_memory,
            zone_close,
        };
        assert_eq!(config.probation, Some(expected), "{file}");
        assert!(config.gate.is_none(), "{file}");
        assert_eq!(config.mu, mu, "{file}");
    }
    // Trials of 2 windows that win by a tenth are the default setting, written out.
    let default = std::fs::read_to_string(dir.join("probation-relative-gain.toml")).unwrap();
    assert_eq!(toml::from_str::<AdapterConfig>(&default).unwrap(), AdapterConfig::default());
}

#[test]
fn an_nnarx_on_probation_reads_every_trial_state_from_the_window() {
    use crate::models::{ModelConfig, NnarxConfig};
    let nnarx = |seed| {
        AnyModel::new(ModelConfig::Nnarx(NnarxConfig { lag: 2, hidden: vec![4] }), 6, 4, seed).unwrap()
    };
    let (plant, start) = (nnarx(1), nnarx(2));
    let mut adapter = on_probation(start.clone(), PROBATION);
    let kept = updates(&mut adapter, &teacher_samples(&plant, 600, 5));
    let checkpoint = adapter.checkpoint();
    let state = checkpoint.probation.as_ref().unwrap();
    assert!(state.trials.iter().all(|t| t.state.is_empty()) && state.line_state.is_none());
    assert!(kept.iter().filter(|u| u.accepted).count() >= 5);
    let last = kept.last().unwrap();
    assert!(fresh_error(&plant, &start, &last.theta) < fresh_error(&plant, &start, start.params()));
}
