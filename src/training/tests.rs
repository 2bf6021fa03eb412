//! Training on a small teacher-student problem: the loss falls, results do not depend on the
//! thread count, interruption keeps the best weights, the δISS penalty lowers the residual.

use super::*;
use crate::models::{AnyModel, ModelConfig, RecurrentModel};
use crate::rng::Rng;

/// Sequences whose outputs come from a random "teacher" LSTM, so a student can fit them exactly.
fn teacher_data(n: usize, samples: usize) -> Vec<Series> {
    let config = ModelConfig::Lstm(crate::models::LstmConfig { hidden: 3 });
    let teacher = AnyModel::new(config, 2, 1, 99).unwrap();
    let mut rng = Rng::new(5);
    (0..n)
        .map(|_| {
            let mut inputs = Vec::with_capacity(samples * 2);
            let mut level = [0.0; 2];
            for k in 0..samples {
                if k % 15 == 0 {
                    level = [rng.uniform_in(-1.0, 1.0), rng.uniform_in(-1.0, 1.0)];
                }
                inputs.extend(level);
            }
            let outputs = teacher.simulate(&teacher.initial_state(), &inputs).unwrap().outputs;
            Series { inputs, outputs }
        })
        .collect()
}

fn student(seed: u64) -> AnyModel {
    AnyModel::new(ModelConfig::Lstm(crate::models::LstmConfig { hidden: 4 }), 2, 1, seed).unwrap()
}

fn small_config() -> TrainingConfig {
    TrainingConfig {
        epochs: 30,
        subsequence_len: 60,
        subsequence_washout: 10,
        washout: 10,
        batch_size: 4,
        learning_rate: 2e-2,
        polish_iterations: 20,
        ..TrainingConfig::default()
    }
}

#[test]
fn training_lowers_the_validation_loss_and_keeps_the_best_weights() {
    let data = teacher_data(12, 150);
    let (train_set, validation) = split_validation(data, 0.25);
    assert_eq!((train_set.len(), validation.len()), (9, 3));
    let mut model = student(1);
    let before = simulation_loss(&model, &validation, 10).unwrap();
    let outcome = train(&mut model, &train_set, &validation, &small_config(), &mut Silent).unwrap();
    let after = simulation_loss(&model, &validation, 10).unwrap();
    assert!(after < 0.2 * before, "{before} -> {after}");
    assert_eq!(after, outcome.validation_loss);
    assert!(outcome.polish_iterations > 0);
}

#[test]
fn results_are_identical_for_one_and_two_threads() {
    let data = teacher_data(8, 120);
    let (train_set, validation) = split_validation(data, 0.25);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut model = student(3);
            train(&mut model, &train_set, &validation, &small_config(), &mut Silent).unwrap();
            model.params().to_vec()
        })
    };
    assert_eq!(run(1), run(2));
}

struct StopAfter(usize);

impl Observer for StopAfter {
    fn report(&mut self, p: &Progress) -> Control {
        if p.iteration >= self.0 {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

#[test]
fn an_interrupted_run_keeps_the_best_weights_so_far() {
    let data = teacher_data(8, 120);
    let (train_set, validation) = split_validation(data, 0.25);
    let mut model = student(4);
    let outcome = train(&mut model, &train_set, &validation, &small_config(), &mut StopAfter(3)).unwrap();
    assert_eq!(outcome.stop_reason, StopReason::Interrupted);
    assert_eq!(outcome.epochs, 3);
    assert_eq!(outcome.polish_iterations, 0);
    assert_eq!(simulation_loss(&model, &validation, 10).unwrap(), outcome.validation_loss);
}

#[test]
fn the_stability_penalty_lowers_the_residual() {
    let data = teacher_data(6, 100);
    let (train_set, validation) = split_validation(data, 0.2);
    let config = TrainingConfig { polish_iterations: 0, epochs: 15, ..small_config() };
    let mut free = student(6);
    train(&mut free, &train_set, &validation, &config, &mut Silent).unwrap();
    let mut penalised = student(6);
    let strict = TrainingConfig { stability_penalty: 10.0, stability_margin: 0.5, ..config };
    train(&mut penalised, &train_set, &validation, &strict, &mut Silent).unwrap();
    let (r_free, r_pen) = (free.stability_residual().unwrap(), penalised.stability_residual().unwrap());
    assert!(r_pen < r_free, "free {r_free}, penalised {r_pen}");
}

#[test]
fn bad_settings_and_empty_data_are_refused() {
    let mut model = student(1);
    let bad = TrainingConfig { subsequence_washout: 100, subsequence_len: 50, ..TrainingConfig::default() };
    assert!(matches!(
        train(&mut model, &teacher_data(2, 60), &[], &bad, &mut Silent),
        Err(TrainingError::Config(e)) if e.setting == "subsequence_washout"
    ));
    let ok = small_config();
    assert!(matches!(train(&mut model, &[], &[], &ok, &mut Silent), Err(TrainingError::NoData(_))));
}
