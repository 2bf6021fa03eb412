//! The solver against dense linear algebra, and the adapter's contract: bounded memory, gaps,
//! rejections, determinism, and convergence to a plant that is itself a network (Proposition 1).

use super::*;
use crate::data::Normalisation;
use crate::models::{AnyModel, LstmConfig, ModelConfig, RecurrentModel};
use crate::rng::Rng;
use nalgebra::{DMatrix, DVector};

/// A normalisation that maps [-1, 1] to itself, so "physical" samples are the model's own units.
pub(super) fn identity() -> Normalisation {
    Normalisation {
        input_min: vec![-1.0; 6],
        input_max: vec![1.0; 6],
        output_min: vec![-1.0; 4],
        output_max: vec![1.0; 4],
    }
}

pub(super) fn lstm(hidden: usize, seed: u64) -> AnyModel {
    AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden }), 6, 4, seed).unwrap()
}

/// Samples of `teacher` driven by piecewise-constant inputs in [-1, 1].
pub(super) fn teacher_samples(teacher: &AnyModel, n: usize, seed: u64) -> Vec<Sample> {
    let mut rng = Rng::new(seed);
    let mut inputs = Vec::with_capacity(n * 6);
    let mut level = [0.0; 6];
    for k in 0..n {
        if k % 7 == 0 {
            level = std::array::from_fn(|_| rng.uniform_in(-1.0, 1.0));
        }
        inputs.extend(level);
    }
    let y = teacher.simulate(&teacher.initial_state(), &inputs).unwrap().outputs;
    (0..n)
        .map(|k| Sample {
            seq: k as u64,
            t: k as f64 * 0.1,
            u: inputs[6 * k..6 * k + 6].to_vec(),
            y: y[4 * k..4 * k + 4].to_vec(),
        })
        .collect()
}

pub(super) fn window_problem(model: &AnyModel, samples: &[Sample], mu: f64) -> WindowProblem {
    WindowProblem {
        initial_state: model.initial_state(),
        inputs: samples.iter().flat_map(|s| s.u.iter().copied()).collect(),
        outputs: samples.iter().flat_map(|s| s.y.iter().copied()).collect(),
        prior: model.params().to_vec(),
        prior_weights: vec![mu; model.n_params()],
        residual_weights: Vec::new(),
    }
}

#[test]
fn one_gauss_newton_step_matches_the_dense_normal_equations() {
    // With no damping to speak of, LM's first step is the Gauss-Newton step of the dense system
    // (JᵀJ + μI) δ = −(Jᵀr): compare the first iterate with a dense solve.
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 11, 2);
    let mut model = lstm(3, 5);
    let problem = window_problem(&model, &samples, 0.3);
    let j = model.window_jacobian(&problem.initial_state, &problem.inputs).unwrap();
    let r =
        DVector::from_iterator(j.outputs.len(), j.outputs.iter().zip(&problem.outputs).map(|(p, m)| p - m));
    let jm: &DMatrix<f64> = &j.d_theta;
    let n = model.n_params();
    let a = jm.transpose() * jm + DMatrix::identity(n, n) * 0.3;
    let expected = -(a.cholesky().unwrap().solve(&(jm.transpose() * &r)));
    let start = model.params().to_vec();
    let settings = SolverSettings { max_iterations: 1, initial_damping: 0.0, ..SolverSettings::default() };
    let outcome = LevenbergMarquardt::new(settings).solve(&mut model, &problem, &start).unwrap();
    if outcome.cost_after < outcome.cost_before {
        let step: Vec<f64> = outcome.theta.iter().zip(&start).map(|(a, b)| a - b).collect();
        for (s, e) in step.iter().zip(expected.iter()) {
            assert!((s - e).abs() <= 1e-9 * (1.0 + e.abs()), "{s} vs {e}");
        }
    } else {
        panic!("the Gauss-Newton step did not decrease the cost");
    }
}

#[test]
fn curvature_weighted_steps_match_the_dense_normal_equations() {
    let mut rng = Rng::new(9);
    assert_first_step_is_dense_gauss_newton(|n| (0..n).map(|_| rng.uniform_in(0.05, 2.0)).collect());
}

#[test]
fn steps_of_a_prior_of_a_few_weights_match_the_dense_normal_equations() {
    // The split readout's two weights, and three weights over five runs, one of them coming
    // back: each group's Gram matrix is formed once per Jacobian.
    assert_first_step_is_dense_gauss_newton(|n| {
        (0..n).map(|i| if i + 10 < n { 0.7 } else { 0.02 }).collect()
    });
    assert_first_step_is_dense_gauss_newton(|n| {
        (0..n).map(|i| [0.3, 1.5, 0.3, 0.05, 1.5][(5 * i / n).min(4)]).collect()
    });
}

/// LM's first step from a tiny damping, for the prior weights `weights(n)` of an LSTM's n
/// weights, against a dense solve of (JᵀJ + W) δ = −Jᵀr.
fn assert_first_step_is_dense_gauss_newton(weights: impl FnOnce(usize) -> Vec<f64>) {
    let teacher = lstm(2, 3);
    let samples = teacher_samples(&teacher, 6, 4);
    let mut model = lstm(2, 8);
    let mut problem = window_problem(&model, &samples, 0.0);
    problem.prior_weights = weights(model.n_params());
    let j = model.window_jacobian(&problem.initial_state, &problem.inputs).unwrap();
    let r =
        DVector::from_iterator(j.outputs.len(), j.outputs.iter().zip(&problem.outputs).map(|(p, m)| p - m));
    let jm: &DMatrix<f64> = &j.d_theta;
    let a = jm.transpose() * jm + DMatrix::from_diagonal(&DVector::from_vec(problem.prior_weights.clone()));
    let expected = -(a.cholesky().unwrap().solve(&(jm.transpose() * &r)));
    let start = model.params().to_vec();
    let settings = SolverSettings { max_iterations: 1, initial_damping: 0.0, ..SolverSettings::default() };
    let outcome = LevenbergMarquardt::new(settings).solve(&mut model, &problem, &start).unwrap();
    assert!(outcome.cost_after < outcome.cost_before);
    for ((t, s), e) in outcome.theta.iter().zip(&start).zip(expected.iter()) {
        assert!((t - s - e).abs() <= 1e-9 * (1.0 + e.abs()));
    }
}

#[test]
fn the_solver_lowers_the_cost_and_never_returns_non_finite_weights() {
    let teacher = lstm(4, 1);
    let samples = teacher_samples(&teacher, 21, 3);
    let mut model = lstm(4, 2);
    let problem = window_problem(&model, &samples, 0.1);
    let start = model.params().to_vec();
    let outcome =
        LevenbergMarquardt::new(SolverSettings::default()).solve(&mut model, &problem, &start).unwrap();
    assert!(outcome.cost_after < 0.5 * outcome.cost_before, "{outcome:?}");
    assert!(outcome.theta.iter().all(|v| v.is_finite()));
    assert_eq!(model.params(), &outcome.theta[..]);
    assert_eq!(problem.cost(&model).unwrap(), outcome.cost_after);
    let mut bad = problem.clone();
    bad.outputs[3] = f64::NAN;
    assert!(LevenbergMarquardt::default().solve(&mut model, &bad, &start).is_err());
    bad = problem.clone();
    bad.prior.pop();
    assert!(matches!(
        LevenbergMarquardt::default().solve(&mut model, &bad, &start),
        Err(ProblemError::Dimension { what: "prior", .. })
    ));
}

fn adapter(model: AnyModel, horizon: usize, mu: f64) -> Adapter {
    let config = AdapterConfig { horizon, mu, warmup: 20, ..AdapterConfig::paper() };
    Adapter::new(model, identity(), config).unwrap()
}

#[test]
fn memory_is_bounded_and_updates_come_every_n_samples() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 2000, 5);
    let mut a = adapter(lstm(3, 2), 10, 0.1);
    let mut ends = Vec::new();
    for s in &samples {
        if let Some(u) = a.push(s).unwrap() {
            ends.push(u.seq_end);
            assert_eq!(u.version, ends.len() as u64);
        }
        assert!(a.held_samples() <= 11);
    }
    // The warm-up runs the estimate over samples 0..20; the first window is 19..=29 (its first
    // sample is the last one the warm-up reached), then one window every 10 samples.
    assert_eq!(ends[0], 29);
    assert!(ends.windows(2).all(|w| w[1] - w[0] == 10));
    assert_eq!(ends.len(), (1999 - 29) / 10 + 1);
}

#[test]
fn bad_samples_are_rejected_and_counted_and_a_gap_restarts_the_window() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 200, 5);
    let mut a = adapter(lstm(3, 2), 10, 0.1);
    for s in &samples[..50] {
        a.push(s).unwrap();
    }
    let mut nan = samples[50].clone();
    nan.y[2] = f64::NAN;
    assert_eq!(a.push(&nan), Err(SampleRejection::NonFinite));
    assert_eq!(a.push(&samples[49]), Err(SampleRejection::Duplicate));
    assert_eq!(a.push(&samples[10]), Err(SampleRejection::OutOfOrder));
    let c = a.counters();
    assert_eq!((c.rejected_non_finite, c.rejected_duplicate, c.rejected_out_of_order), (1, 1, 1));
    let version = a.version();
    // Jump from 49 to 100: no update may span the gap; the next comes after a new warm-up and window.
    let mut next_end = None;
    for s in &samples[100..] {
        if let Some(u) = a.push(s).unwrap() {
            next_end.get_or_insert(u.seq_end);
        }
    }
    assert_eq!(a.counters().gaps, 1);
    assert_eq!(next_end, Some(100 + 19 + 10));
    assert!(a.version() > version);
}

#[test]
fn a_sample_of_the_wrong_size_is_refused_and_a_jump_of_the_clock_is_a_gap() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 200, 5);
    let mut a = adapter(lstm(3, 2), 10, 0.1).with_sampling_time(0.1);
    for s in &samples[..50] {
        a.push(s).unwrap();
    }
    let mut short = samples[50].clone();
    short.u.pop();
    assert_eq!(a.push(&short), Err(SampleRejection::WrongDimensions));
    let mut long = samples[50].clone();
    long.y.push(0.0);
    assert_eq!(a.push(&long), Err(SampleRejection::WrongDimensions));
    assert_eq!((a.counters().rejected_dimensions, a.counters().gaps), (2, 0));
    // Seq goes on by one, but the plant's clock skipped 5 s: the window restarts, and the next
    // update comes after a new warm-up and window, as after a gap in seq. A clock that jitters
    // within 1 % of τ is no gap.
    let mut next_end = None;
    for (i, s) in samples[50..].iter().enumerate() {
        let jitter = if i % 2 == 0 { 0.0004 } else { -0.0004 };
        let late = Sample { t: s.t + 5.0 + jitter, ..s.clone() };
        if let Some(u) = a.push(&late).unwrap() {
            next_end.get_or_insert(u.seq_end);
        }
    }
    assert_eq!(a.counters().gaps, 1);
    assert_eq!(next_end, Some(50 + 19 + 10));
}

#[test]
fn the_same_samples_give_the_same_updates_bit_for_bit() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 400, 5);
    let run = || {
        let mut a = adapter(lstm(3, 2), 10, 0.1);
        samples
            .iter()
            .filter_map(|s| a.push(s).unwrap())
            .map(|u| (u.version, u.theta, u.cost_after))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn adapters_sharing_a_thread_do_not_see_each_other() {
    // The solve buffers belong to the thread: an adapter whose windows alternate, on one
    // thread, with those of a larger LSTM and of a GRU gives the updates it gives alone.
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 300, 5);
    let updates =
        |a: &mut Adapter, s: &Sample| a.push(s).unwrap().map(|u| (u.version, u.theta, u.cost_after));
    let mut alone = adapter(lstm(3, 2), 10, 0.1);
    let expected: Vec<_> = samples.iter().filter_map(|s| updates(&mut alone, s)).collect();
    let gru = AnyModel::new(ModelConfig::Gru(crate::models::GruConfig { hidden: 5 }), 6, 4, 3).unwrap();
    let mut others = [adapter(lstm(6, 4), 10, 0.1), adapter(gru, 7, 0.1)];
    let mut shared = adapter(lstm(3, 2), 10, 0.1);
    let mut got = Vec::new();
    for s in &samples {
        for other in &mut others {
            other.push(s).unwrap();
        }
        got.extend(updates(&mut shared, s));
    }
    assert!(others.iter().all(|o| o.counters().windows > 0));
    assert_eq!(got, expected);
}

#[test]
fn weights_converge_to_a_plant_that_is_the_network_itself() {
    // Proposition 1: the plant is the network with weights Θ°; started from a perturbed Θ with
    // a small μ, the error ε = ‖Θ° − Θ*‖² falls.
    let teacher = lstm(3, 11);
    let samples = teacher_samples(&teacher, 3000, 12);
    let mut rng = Rng::new(13);
    let mut student = teacher.clone();
    let perturbed: Vec<f64> = teacher.params().iter().map(|t| t + 0.05 * rng.uniform_in(-1.0, 1.0)).collect();
    student.set_params(&perturbed).unwrap();
    let error = |theta: &[f64]| theta.iter().zip(teacher.params()).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    let eps0 = error(&perturbed);
    let mut a = adapter(student, 10, 1e-3);
    let mut eps = Vec::new();
    for s in &samples {
        if let Some(u) = a.push(s).unwrap() {
            eps.push(error(&u.theta));
        }
    }
    let last = *eps.last().unwrap();
    assert!(last < 0.5 * eps0, "ε from {eps0:.3e} to {last:.3e}");
}

#[test]
fn the_reference_solver_agrees_with_levenberg_marquardt() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 11, 7);
    let mut model = lstm(3, 4);
    let problem = window_problem(&model, &samples, 0.1);
    let start = model.params().to_vec();
    let lm = LevenbergMarquardt::new(SolverSettings {
        cost_tolerance: 1e-12,
        max_iterations: 200,
        ..Default::default()
    })
    .solve(&mut model, &problem, &start)
    .unwrap();
    let reference = reference_solve(&mut model, &problem, &start, 1e-10, 20_000).unwrap();
    // The problem is not convex: LM may find a lower point, but never a worse one than 0.1 %.
    let gap = (lm.cost_after - reference.cost_after) / reference.cost_after;
    assert!(gap < 1e-3, "LM {} vs L-BFGS {}", lm.cost_after, reference.cost_after);
}

#[test]
fn window_problem_files_round_trip_and_refuse_mismatches() {
    use crate::model_file::{ModelFile, Provenance, StopReason, TrainingOutcome, MODEL_FORMAT_VERSION};
    let model = lstm(3, 1);
    let samples = teacher_samples(&model, 11, 7);
    let problem = window_problem(&model, &samples, 0.1);
    let file = WindowProblemFile {
        format_version: PROBLEM_FORMAT_VERSION,
        model: ModelFile {
            format_version: MODEL_FORMAT_VERSION,
            signals: crate::signals::Signals::reactor2(),
            model,
            normalisation: identity(),
            provenance: Provenance {
                program: "test".into(),
                data_seed: 0,
                training_sequences: 0,
                validation_sequences: 0,
                training: serde_json::Value::Null,
                outcome: TrainingOutcome {
                    epochs: 0,
                    polish_iterations: 0,
                    train_loss: 0.0,
                    validation_loss: 0.0,
                    stop_reason: StopReason::Completed,
                    seconds: 0.0,
                },
            },
        },
        horizon: 10,
        mu: 0.1,
        seq_end: 10,
        problem,
    };
    let text = file.to_json();
    let back = WindowProblemFile::from_json(&text).unwrap();
    assert_eq!(back.problem, file.problem);
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["problem"]["initial_state"].as_array_mut().unwrap().push(serde_json::json!(0.0));
    assert!(matches!(WindowProblemFile::from_json(&value.to_string()), Err(ProblemFileError::Problem(_))));
    assert!(matches!(
        WindowProblemFile::from_json(&text[..text.len() - 40]),
        Err(ProblemFileError::Format(_))
    ));
    let newer = text.replacen("\"format_version\": 1", "\"format_version\": 2", 1);
    assert!(matches!(WindowProblemFile::from_json(&newer), Err(ProblemFileError::Version(2))));
}

#[test]
fn a_restored_checkpoint_continues_bit_for_bit() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 600, 5);
    let mut straight = adapter(lstm(3, 2), 10, 0.1);
    let expected: Vec<_> =
        samples.iter().filter_map(|s| straight.push(s).unwrap()).map(|u| (u.version, u.theta)).collect();
    let mut first = adapter(lstm(3, 2), 10, 0.1);
    let mut got: Vec<_> =
        samples[..333].iter().filter_map(|s| first.push(s).unwrap()).map(|u| (u.version, u.theta)).collect();
    let text = serde_json::to_string(&first.checkpoint()).unwrap();
    let mut resumed = adapter(lstm(3, 2), 10, 0.1);
    resumed.restore(&serde_json::from_str(&text).unwrap()).unwrap();
    got.extend(samples[333..].iter().filter_map(|s| resumed.push(s).unwrap()).map(|u| (u.version, u.theta)));
    assert_eq!(got, expected);
    let mut bad = first.checkpoint();
    bad.theta.pop();
    assert!(resumed.restore(&bad).is_err());
    bad = first.checkpoint();
    bad.start_state[0] = f64::INFINITY;
    assert!(resumed.restore(&bad).is_err());
}

/// A 30-unit ESN whose readout is the teacher's moved by up to 0.1, one window of the
/// teacher's samples, and the moved readout.
pub(super) fn perturbed_esn() -> (AnyModel, Vec<Sample>, Vec<f64>) {
    use crate::models::EsnConfig;
    let config = ModelConfig::Esn(EsnConfig { units: 30, ..EsnConfig::default() });
    let teacher = AnyModel::new(config.clone(), 6, 4, 1).unwrap();
    let samples = teacher_samples(&teacher, 11, 3);
    let mut model = AnyModel::new(config, 6, 4, 1).unwrap();
    let mut rng = Rng::new(2);
    let perturbed: Vec<f64> = teacher.params().iter().map(|t| t + 0.1 * rng.uniform_in(-1.0, 1.0)).collect();
    model.set_params(&perturbed).unwrap();
    (model, samples, perturbed)
}

#[test]
fn the_esn_readout_update_is_the_exact_minimiser() {
    let (mut model, samples, perturbed) = perturbed_esn();
    let mut problem = window_problem(&model, &samples, 0.05);
    problem.prior_weights[3] = 2.0; // a non-uniform weight, as the curvature prior gives
    let exact = solve_readout(&mut model, &problem).unwrap();
    assert!(exact.cost_after < exact.cost_before);
    // The gradient of the cost vanishes at the closed-form solution.
    let j = model.window_jacobian(&problem.initial_state, &problem.inputs).unwrap();
    let r =
        DVector::from_iterator(j.outputs.len(), j.outputs.iter().zip(&problem.outputs).map(|(p, m)| p - m));
    let g = j.d_theta.transpose() * r;
    for (k, gk) in g.iter().enumerate() {
        let full = gk + problem.prior_weights[k] * (exact.theta[k] - problem.prior[k]);
        assert!(full.abs() < 1e-9, "gradient {k}: {full}");
    }
    // Levenberg-Marquardt reaches the same point.
    let settings = SolverSettings { cost_tolerance: 1e-14, max_iterations: 50, ..SolverSettings::default() };
    let lm = LevenbergMarquardt::new(settings).solve(&mut model, &problem, &perturbed).unwrap();
    assert!((lm.cost_after - exact.cost_after).abs() <= 1e-9 * exact.cost_after.max(1e-12));
}

#[test]
fn the_information_prior_with_no_forgetting_is_batch_least_squares() {
    use crate::models::EsnConfig;
    let config = ModelConfig::Esn(EsnConfig { units: 20, ..EsnConfig::default() });
    let teacher = AnyModel::new(config.clone(), 6, 4, 1).unwrap();
    let samples = teacher_samples(&teacher, 120, 3);
    let start = AnyModel::new(config, 6, 4, 1).unwrap();
    let theta0 = start.params().to_vec();
    let mu = 0.5;
    let adapter_config = AdapterConfig {
        horizon: 10,
        mu,
        prior: PriorWeighting::Information { decay: 1.0 },
        warmup: 15,
        ..AdapterConfig::paper()
    };
    let mut a = Adapter::new(start, identity(), adapter_config).unwrap();
    let mut problems = Vec::new();
    for s in &samples {
        if a.push(s).unwrap().is_some() {
            problems.push(a.last_problem().unwrap().clone());
        }
    }
    assert!(problems.len() >= 9);
    // Batch: (Σ ΦᵀΦ + μI) θ_i = Σ Φᵀ y_i + μ θ0_i for every output i.
    let features = 21;
    let mut gram = DMatrix::<f64>::identity(features, features) * mu;
    let mut rhs = DMatrix::<f64>::zeros(features, 4);
    for p in &problems {
        let phi = reservoir_features(a.model(), p).unwrap();
        gram += phi.transpose() * &phi;
        let y = DMatrix::from_row_slice(phi.nrows(), 4, &p.outputs);
        rhs += phi.transpose() * y;
    }
    let theta0 = DMatrix::from_row_slice(4, features, &theta0).transpose();
    rhs += &theta0 * mu;
    let batch = gram.cholesky().unwrap().solve(&rhs);
    let recursive = DMatrix::from_row_slice(4, features, a.theta()).transpose();
    let scale = batch.amax();
    assert!((batch - recursive).amax() < 1e-8 * scale.max(1.0));
    // Other families refuse it.
    let refused = Adapter::new(
        lstm(2, 1),
        identity(),
        AdapterConfig { prior: PriorWeighting::Information { decay: 1.0 }, ..AdapterConfig::paper() },
    );
    assert!(refused.is_err());
}

#[test]
fn the_stability_guard_keeps_a_condition_that_held() {
    // A student whose δISS condition holds (small weights) adapting, with almost no prior, to a
    // teacher whose weights are large: unguarded steps would break the condition.
    let mut student = lstm(3, 2);
    let small: Vec<f64> = student.params().iter().map(|t| 0.05 * t).collect();
    student.set_params(&small).unwrap();
    assert!(student.stability_residual().unwrap() < 0.0);
    let mut teacher = lstm(3, 9);
    let large: Vec<f64> = teacher.params().iter().map(|t| 4.0 * t).collect();
    teacher.set_params(&large).unwrap();
    let samples = teacher_samples(&teacher, 600, 5);
    let run = |guard: bool| {
        let config = AdapterConfig {
            horizon: 10,
            mu: 1e-6,
            warmup: 20,
            stability_guard: guard,
            ..AdapterConfig::paper()
        };
        let mut a = Adapter::new(student.clone(), identity(), config).unwrap();
        let mut residuals = Vec::new();
        for s in &samples {
            if let Some(u) = a.push(s).unwrap() {
                let mut m = student.clone();
                m.set_params(&u.theta).unwrap();
                residuals.push(m.stability_residual().unwrap());
            }
        }
        (a.counters().guarded, residuals)
    };
    let (guarded, residuals) = run(true);
    assert!(guarded > 0, "the guard never acted");
    assert!(residuals.iter().all(|&r| r < 0.0));
    let (unguarded, residuals) = run(false);
    assert_eq!(unguarded, 0);
    assert!(residuals.iter().any(|&r| r >= 0.0), "the test does not exercise the guard");
}

#[test]
fn overlapping_windows_update_every_n_samples_with_w_plus_one_held() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 500, 5);
    let config =
        AdapterConfig { horizon: 10, window: Some(25), mu: 0.1, warmup: 20, ..AdapterConfig::paper() };
    let mut a = Adapter::new(lstm(3, 2), identity(), config).unwrap();
    let mut ends = Vec::new();
    for s in &samples {
        if let Some(u) = a.push(s).unwrap() {
            ends.push(u.seq_end);
            assert_eq!(a.last_problem().unwrap().outputs.len(), 26 * 4);
        }
        assert!(a.held_samples() <= 26);
    }
    // The first window is full at 19 + 25 = 44, then one every 10 samples.
    assert_eq!(ends[0], 44);
    assert!(ends.windows(2).all(|w| w[1] - w[0] == 10));
    let bad = AdapterConfig { horizon: 10, window: Some(5), ..AdapterConfig::paper() };
    assert!(Adapter::new(lstm(3, 2), identity(), bad).is_err());
}

#[test]
fn refused_settings_name_the_setting_at_fault() {
    let refused = |config: AdapterConfig| config.validate().unwrap_err().setting;
    let paper = AdapterConfig::paper();
    assert_eq!(refused(AdapterConfig { horizon: 0, ..paper.clone() }), "horizon");
    assert_eq!(refused(AdapterConfig { mu: f64::NAN, ..paper.clone() }), "mu");
    assert_eq!(refused(AdapterConfig { loss: WindowLoss::huber(-1.0), ..paper.clone() }), "loss.threshold");
    let gate = GateSettings { dead_zone: -1.0, ..GateSettings::recent(3) };
    assert_eq!(refused(AdapterConfig { gate: Some(gate), ..paper.clone() }), "gate.dead_zone");
    // Settings that are valid alone but do not fit the model.
    let information = AdapterConfig { prior: PriorWeighting::Information { decay: 1.0 }, ..paper };
    let error = Adapter::new(lstm(3, 1), identity(), information).unwrap_err();
    assert_eq!(error.setting, "prior");
    assert!(error.to_string().contains("ESN"), "{error}");
}

#[test]
fn the_switched_settings_are_every_table_that_can_be_written_off() {
    let schema = serde_json::to_value(schemars::schema_for!(AdapterConfig)).unwrap();
    let mut switched: Vec<&str> = schema["properties"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(_, property)| property["$ref"].as_str().is_some_and(|r| r.ends_with("OrOff")))
        .map(|(key, _)| key.as_str())
        .collect();
    switched.sort_unstable();
    let mut listed = AdapterConfig::SWITCHED.to_vec();
    listed.sort_unstable();
    assert_eq!(switched, listed);
}
