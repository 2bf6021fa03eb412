//! Huber's loss in the window problem: the weighted residuals and Jacobian, the ESN's closed
//! form under weights, an outlier's pull on the weights, and a checkpoint that carries the
//! running residual scale.

use super::tests::{identity, lstm, perturbed_esn, teacher_samples, window_problem};
use super::*;
use crate::models::{AnyModel, EsnConfig, ModelConfig, RecurrentModel, WindowJacobian, Workspace};
use crate::rng::Rng;

/// Weights in [0.1, 2] for every residual of `problem`.
fn some_weights(problem: &WindowProblem, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    problem.outputs.iter().map(|_| rng.uniform_in(0.1, 2.0)).collect()
}

#[test]
fn residual_weights_scale_each_residual_and_its_jacobian_row_by_their_root() {
    let teacher = lstm(3, 1);
    let model = lstm(3, 2);
    let samples = teacher_samples(&teacher, 11, 4);
    let plain = window_problem(&model, &samples, 0.1);
    let weighted = WindowProblem { residual_weights: some_weights(&plain, 7), ..plain.clone() };
    let linearise = |problem: &WindowProblem| {
        let (mut jacobian, mut residuals) = (WindowJacobian::empty(), Vec::new());
        problem.linearise(&model, &mut Workspace::default(), &mut jacobian, &mut residuals).unwrap();
        (jacobian.d_theta, residuals)
    };
    let (j, r) = linearise(&plain);
    let (jw, rw) = linearise(&weighted);
    for (i, w) in weighted.residual_weights.iter().enumerate() {
        assert!((rw[i] - w.sqrt() * r[i]).abs() <= 1e-15 * r[i].abs().max(1.0));
        assert!((jw.row(i) - j.row(i) * w.sqrt()).amax() <= 1e-15 * j.row(i).amax().max(1.0));
    }
    // The cost is Σ v r² plus the prior, and the plain residuals path agrees with linearise.
    let expected: f64 = r.iter().zip(&weighted.residual_weights).map(|(r, w)| w * r * r).sum::<f64>()
        + weighted.prior_cost(model.params());
    assert!((weighted.cost(&model).unwrap() - expected).abs() <= 1e-14 * expected);
    let mut direct = Vec::new();
    weighted.residuals(&model, &mut direct).unwrap();
    assert_eq!(direct, rw);
}

#[test]
fn bad_residual_weights_are_refused() {
    let model = lstm(3, 2);
    let samples = teacher_samples(&lstm(3, 1), 11, 4);
    let mut problem = window_problem(&model, &samples, 0.1);
    problem.residual_weights = vec![1.0; problem.outputs.len() - 1];
    assert!(matches!(
        problem.validate(&model),
        Err(ProblemError::Dimension { what: "residual_weights", .. })
    ));
    problem.residual_weights = vec![1.0; problem.outputs.len()];
    problem.residual_weights[3] = -1.0;
    assert!(problem.validate(&model).is_err());
    problem.residual_weights[3] = f64::NAN;
    assert!(problem.validate(&model).is_err());
}

#[test]
fn the_esn_closed_form_solves_the_weighted_problem_as_levenberg_marquardt_does() {
    let (mut model, samples, perturbed) = perturbed_esn();
    let plain = window_problem(&model, &samples, 0.05);
    let problem = WindowProblem { residual_weights: some_weights(&plain, 9), ..plain };
    let exact = solve_readout(&mut model, &problem).unwrap();
    let settings = SolverSettings { cost_tolerance: 1e-14, max_iterations: 50, ..SolverSettings::default() };
    let lm = LevenbergMarquardt::new(settings).solve(&mut model, &problem, &perturbed).unwrap();
    assert!((lm.cost_after - exact.cost_after).abs() <= 1e-9 * exact.cost_after);
    let gap = exact.theta.iter().zip(&lm.theta).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(gap < 1e-6, "closed form and Levenberg-Marquardt differ by {gap}");
}

/// An adapter on `model` with the paper's μ and the given loss.
fn adapter(model: AnyModel, loss: WindowLoss) -> Adapter {
    let config = AdapterConfig { horizon: 10, mu: 0.1, loss, warmup: 20, ..AdapterConfig::paper() };
    Adapter::new(model, identity(), config).unwrap()
}

#[test]
fn a_window_with_one_outlier_pulls_the_weights_less_under_hubers_loss() {
    // The plant is the network itself, measured with small noise, except for one sample a
    // hundred times further off in the first window: the squared loss chases it, Huber's not.
    let teacher = lstm(3, 1);
    let mut samples = teacher_samples(&teacher, 31, 5);
    let mut rng = Rng::new(8);
    for s in &mut samples {
        s.y.iter_mut().for_each(|y| *y += 1e-3 * rng.uniform_in(-1.0, 1.0));
    }
    samples[25].y[1] += 0.1;
    let step = |loss: WindowLoss| {
        let mut adapter = adapter(teacher.clone(), loss);
        let update = samples.iter().find_map(|s| adapter.push(s).unwrap()).unwrap();
        update.theta.iter().zip(teacher.params()).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt()
    };
    let (squared, huber) = (step(WindowLoss::Squared), step(WindowLoss::huber(1.0)));
    assert!(huber < 0.2 * squared, "Huber step {huber}, squared step {squared}");
}

#[test]
fn the_residual_scale_survives_a_checkpoint_bit_for_bit() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 400, 5);
    let run = |adapter: &mut Adapter, samples: &[Sample]| -> Vec<(u64, Vec<f64>)> {
        samples.iter().filter_map(|s| adapter.push(s).unwrap()).map(|u| (u.version, u.theta)).collect()
    };
    let loss = WindowLoss::huber(0.5);
    let expected = run(&mut adapter(lstm(3, 2), loss), &samples);
    let mut first = adapter(lstm(3, 2), loss);
    let mut got = run(&mut first, &samples[..222]);
    let continuation = expected[got.len()..].to_vec();
    let checkpoint = first.checkpoint();
    assert!(checkpoint.residual_scale.is_some_and(|s| s > 0.0));
    let text = serde_json::to_string(&checkpoint).unwrap();
    let mut resumed = adapter(lstm(3, 2), loss);
    resumed.restore(&serde_json::from_str(&text).unwrap()).unwrap();
    got.extend(run(&mut resumed, &samples[222..]));
    assert_eq!(got, expected);
    // Without its scale the resumed run is another one: the scale is part of the state.
    let mut forgetful = adapter(lstm(3, 2), loss);
    forgetful.restore(&AdapterCheckpoint { residual_scale: None, ..checkpoint.clone() }).unwrap();
    assert_ne!(run(&mut forgetful, &samples[222..]), continuation);
    let bad = AdapterCheckpoint { residual_scale: Some(f64::NAN), ..checkpoint };
    assert!(resumed.restore(&bad).is_err());
}

#[test]
fn the_information_prior_refuses_hubers_loss() {
    let model =
        AnyModel::new(ModelConfig::Esn(EsnConfig { units: 10, ..EsnConfig::default() }), 6, 4, 1).unwrap();
    let config = AdapterConfig {
        prior: PriorWeighting::Information { decay: 0.9 },
        loss: WindowLoss::huber(1.0),
        ..AdapterConfig::paper()
    };
    assert!(Adapter::new(model, identity(), config).unwrap_err().reason.contains("squared loss"));
}
