//! The validation gate and the noise-following prior in the adapter: a window's outlier is
//! kept out of force and published as a candidate, a real change of the plant gets through,
//! noisy samples raise the prior, and both states survive a checkpoint bit for bit.

use super::tests::{identity, lstm, teacher_samples};
use super::*;
use crate::models::{AnyModel, RecurrentModel};
use crate::rng::Rng;

fn gated(model: AnyModel, gate: Option<GateSettings>, noise: Option<NoiseFollowing>) -> Adapter {
    let config = AdapterConfig {
        horizon: 10,
        mu: 0.01,
        warmup: 20,
        gate,
        noise_following: noise,
        ..AdapterConfig::paper()
    };
    Adapter::new(model, identity(), config).unwrap()
}

const GATE: GateSettings = GateSettings {
    windows: 5,
    archive: 0,
    archive_windows: 3,
    archive_every: 10,
    archive_give_back: 0.0,
    dead_zone: 0.0,
    change_ratio: 0.0,
    significance: 0.0,
};

fn updates(adapter: &mut Adapter, samples: &[Sample]) -> Vec<Update> {
    samples.iter().filter_map(|s| adapter.push(s).unwrap()).collect()
}

#[test]
fn an_outlier_window_is_kept_out_of_force_and_published_as_a_candidate() {
    // The model is the plant: every window it is shown is explained, but one.
    let teacher = lstm(3, 1);
    let mut samples = teacher_samples(&teacher, 300, 4);
    for s in &mut samples[255..258] {
        s.y[1] += 0.5;
    }
    let mut open = gated(teacher.clone(), None, None);
    let mut gate = gated(teacher.clone(), Some(GATE), None);
    let (free, kept) = (updates(&mut open, &samples), updates(&mut gate, &samples));
    // The window that holds the outlier's samples 255 to 257.
    let outlier = |u: &Update| (258..268).contains(&u.seq_end);
    let took = free.iter().find(|u| outlier(u)).unwrap();
    assert!(took.accepted, "without the gate the outlier's window moves the weights");
    let refused = kept.iter().find(|u| outlier(u)).unwrap();
    assert!(!refused.accepted);
    let candidate = refused.candidate.as_ref().expect("the refused update is a candidate");
    assert_ne!(candidate, &refused.theta);
    assert_eq!(refused.theta, teacher.params(), "the weights in force stay the plant's");
    assert!(gate.counters().gated >= 1);
    assert_eq!(gate.counters().gated, kept.iter().filter(|u| u.candidate.is_some()).count() as u64);
    assert!(
        kept.iter().all(|u| !(u.accepted && u.candidate.is_some())),
        "an update in force is no candidate"
    );
}

#[test]
fn a_change_of_the_plant_gets_through_the_gate() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 600, 5);
    let start = lstm(3, 2);
    // The error of weights `theta` on a run of the plant none of the windows saw.
    let fresh = teacher_samples(&teacher, 300, 55);
    let inputs: Vec<f64> = fresh.iter().flat_map(|s| s.u.iter().copied()).collect();
    let error = |theta: &[f64]| -> f64 {
        let mut model = start.clone();
        model.set_params(theta).unwrap();
        let predicted = model.simulate(&model.initial_state(), &inputs).unwrap().outputs;
        fresh.iter().flat_map(|s| s.y.iter().copied()).zip(predicted).map(|(y, p)| (y - p).powi(2)).sum()
    };
    let mut gate = gated(start.clone(), Some(GATE), None);
    let kept = updates(&mut gate, &samples);
    let accepted = kept.iter().filter(|u| u.accepted).count();
    assert!(accepted >= 10, "{accepted} of {} accepted", kept.len());
    // Accepted updates explain the recent windows better, and the plant as a whole too.
    let last = kept.last().unwrap();
    let first_cost = kept.iter().find(|u| u.cost_before.is_finite()).unwrap().cost_before;
    assert!(last.cost_before < 0.5 * first_cost, "{} against {first_cost}", last.cost_before);
    assert!(error(&last.theta) < error(start.params()));
}

#[test]
fn with_no_window_to_score_the_gate_puts_nothing_in_force() {
    let teacher = lstm(3, 1);
    let mut samples = teacher_samples(&teacher, 200, 6);
    // Every window follows a gap: the gate never holds a window before the current one.
    for (k, s) in samples.iter_mut().enumerate() {
        s.seq = k as u64 + 1000 * (k as u64 / 11);
    }
    let config =
        AdapterConfig { horizon: 10, mu: 0.01, warmup: 20, gate: Some(GATE), ..AdapterConfig::paper() };
    let mut gate = Adapter::new(lstm(3, 2), identity(), AdapterConfig { warmup: 0, ..config }).unwrap();
    let kept = updates(&mut gate, &samples);
    assert!(!kept.is_empty());
    assert!(kept.iter().all(|u| !u.accepted && u.candidate.is_some()), "{kept:?}");
    assert_eq!(gate.theta(), lstm(3, 2).params());
}

/// `samples` with white noise of `sigma` on every output.
fn noisy(samples: &[Sample], sigma: f64, seed: u64) -> Vec<Sample> {
    let mut rng = Rng::new(seed);
    samples
        .iter()
        .map(|s| Sample { y: s.y.iter().map(|y| y + sigma * rng.normal()).collect(), ..s.clone() })
        .collect()
}

#[test]
fn noisy_samples_raise_the_prior_by_their_variance() {
    let teacher = lstm(3, 1);
    let clean = teacher_samples(&teacher, 300, 7);
    let sigma = 0.02;
    let follow = NoiseFollowing { reference: 0.01, smoothing: 0.9 };
    let prior_weight = |samples: &[Sample]| {
        let mut adapter = gated(teacher.clone(), None, Some(follow));
        updates(&mut adapter, samples);
        adapter.last_problem().unwrap().prior_weights[0]
    };
    // The model is the plant: the residuals are the noise alone.
    let expected = 0.01 * follow.factor(Some(sigma * sigma));
    let got = prior_weight(&noisy(&clean, sigma, 8));
    assert!((got / expected - 1.0).abs() < 0.3, "prior weight {got}, expected about {expected}");
    // Without noise the prior is as set, to within the model's own second differences.
    assert!((prior_weight(&clean) / 0.01 - 1.0).abs() < 1e-3);
}

#[test]
fn the_gate_and_the_noise_variance_survive_a_checkpoint_bit_for_bit() {
    let teacher = lstm(3, 1);
    let samples = noisy(&teacher_samples(&teacher, 500, 9), 0.01, 10);
    // The recent windows only, and with older stretches (two of two windows, one every five).
    let archived =
        GateSettings { archive: 2, archive_windows: 2, archive_every: 5, archive_give_back: 0.5, ..GATE };
    for settings in [GATE, archived] {
        let make = || gated(lstm(3, 2), Some(settings), Some(NoiseFollowing::with_reference(0.01)));
        let run = |adapter: &mut Adapter, samples: &[Sample]| -> Vec<(u64, bool, Vec<f64>)> {
            updates(adapter, samples).into_iter().map(|u| (u.version, u.accepted, u.theta)).collect()
        };
        let expected = run(&mut make(), &samples);
        let mut first = make();
        let mut got = run(&mut first, &samples[..333]);
        let checkpoint = first.checkpoint();
        assert!(checkpoint.noise_variance.is_some_and(|v| v > 0.0));
        let gate = checkpoint.gate.as_ref().expect("the gate's state is checkpointed");
        assert!(!gate.recent.samples.is_empty());
        assert_eq!(gate.archive.len(), settings.archive, "{settings:?}");
        let text = serde_json::to_string(&checkpoint).unwrap();
        let mut resumed = make();
        resumed.restore(&serde_json::from_str(&text).unwrap()).unwrap();
        got.extend(run(&mut resumed, &samples[333..]));
        assert_eq!(got, expected, "{settings:?}");
        // A checkpoint without the gate's samples does not fit a gated adapter, nor one with
        // them an adapter without the gate.
        let missing = AdapterCheckpoint { gate: None, ..checkpoint.clone() };
        assert!(make().restore(&missing).is_err());
        assert!(gated(lstm(3, 2), None, None).restore(&checkpoint).is_err());
        let bad = AdapterCheckpoint { noise_variance: Some(-1.0), ..checkpoint };
        assert!(make().restore(&bad).is_err());
    }
}

#[test]
fn the_dead_zone_keeps_a_right_model_in_force_and_lets_a_wrong_one_move() {
    let teacher = lstm(3, 1);
    let zoned = GateSettings { dead_zone: 4.0, ..GATE };
    let refused = |gate| AdapterConfig { gate: Some(gate), ..AdapterConfig::default() }.validate();
    assert!(refused(GateSettings { dead_zone: -1.0, ..GATE }).is_err());
    assert!(refused(GateSettings { change_ratio: 1.0, ..GATE }).unwrap_err().reason.contains("archive"));
    assert!(refused(GateSettings { change_ratio: f64::NAN, archive: 2, ..GATE }).is_err());
    let noise = Some(NoiseFollowing::with_reference(1e-3));
    // A right model on noisy samples: what it gets wrong is the noise, within the zone.
    let mut rng = Rng::new(9);
    let mut noisy = teacher_samples(&teacher, 600, 6);
    for s in &mut noisy {
        s.y.iter_mut().for_each(|y| *y += 0.01 * rng.normal());
    }
    let mut open = gated(teacher.clone(), Some(GATE), noise);
    let mut still = gated(teacher.clone(), Some(zoned), noise).with_model_error(1e-6);
    let (free, kept) = (updates(&mut open, &noisy), updates(&mut still, &noisy));
    assert!(free.iter().any(|u| u.accepted), "without the zone some noise is fitted");
    assert!(kept.iter().all(|u| !u.accepted), "within the zone no update is put in force");
    assert_eq!(kept.last().unwrap().theta, teacher.params());
    // Without the model's own error the zone has no unit, and the gate is the plain one.
    let mut unknown = gated(teacher.clone(), Some(zoned), noise);
    let verdicts =
        |updates: &[Update]| updates.iter().map(|u| (u.accepted, u.theta.clone())).collect::<Vec<_>>();
    assert_eq!(verdicts(&updates(&mut unknown, &noisy)), verdicts(&free));
    // A wrong model is far outside the zone: it moves as it would without it.
    let samples = teacher_samples(&teacher, 600, 5);
    let mut wrong = gated(lstm(3, 2), Some(zoned), None).with_model_error(1e-6);
    let moved = updates(&mut wrong, &samples);
    assert!(moved.iter().filter(|u| u.accepted).count() >= 10);
    let first_cost = moved.iter().find(|u| u.cost_before.is_finite()).unwrap().cost_before;
    assert!(moved.last().unwrap().cost_before < 0.5 * first_cost);
}
