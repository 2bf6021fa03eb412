//! The arrival-cost prior against dense linear algebra: its covariance update, its solver's
//! step and minimiser, its reduction to the scalar prior, and its checkpoint.

use super::tests::{identity, lstm, teacher_samples, window_problem};
use super::*;
use crate::models::RecurrentModel;
use crate::rng::Rng;
use nalgebra::{DMatrix, DVector};

/// A symmetric positive definite covariance: (μI + AᵀA)⁻¹ for a random A.
fn random_covariance(n: usize, mu: f64, seed: u64) -> DMatrix<f64> {
    let mut rng = Rng::new(seed);
    let a = DMatrix::from_fn(n / 2, n, |_, _| rng.uniform_in(-1.0, 1.0));
    (DMatrix::identity(n, n) * mu + a.transpose() * a).try_inverse().unwrap()
}

fn residuals(model: &dyn RecurrentModel, problem: &WindowProblem) -> DVector<f64> {
    let mut r = Vec::new();
    problem.residuals(model, &mut r).unwrap();
    DVector::from_vec(r)
}

#[test]
fn the_covariance_update_is_the_dense_information_update() {
    let n = 12;
    let mu = 0.7;
    let p = random_covariance(n, mu, 1);
    let mut rng = Rng::new(2);
    let j = DMatrix::from_fn(5, n, |_, _| rng.uniform_in(-1.0, 1.0));
    let (forgetting, q, rho) = (0.9, 0.05, 0.2);
    let p0: Vec<f64> = (0..n).map(|i| (1.0 + i as f64) / mu).collect();
    let mut arrival = ArrivalCost { covariance: p.clone(), initial_variance: p0.clone() };
    arrival.absorb(&j, forgetting, q, rho).unwrap();
    let posterior = (p.try_inverse().unwrap() + j.transpose() * &j).try_inverse().unwrap();
    let expected = posterior * ((1.0 - rho) / forgetting)
        + DMatrix::identity(n, n) * q
        + DMatrix::from_diagonal(&DVector::from_vec(p0)) * rho;
    assert!((&arrival.covariance - &expected).amax() < 1e-12 * expected.amax());
    assert_eq!(arrival.covariance, arrival.covariance.transpose());
    assert!(arrival.absorb(&DMatrix::zeros(5, n + 1), 1.0, 0.0, 0.0).is_err());
}

#[test]
fn the_first_step_and_the_minimiser_match_the_dense_system() {
    let teacher = lstm(2, 1);
    let samples = teacher_samples(&teacher, 11, 2);
    let mut model = lstm(2, 5);
    let n = model.n_params();
    let problem = window_problem(&model, &samples, 0.3);
    let p = random_covariance(n, 0.3, 3);
    let m = p.clone().try_inverse().unwrap();
    let arrival = ArrivalCost { covariance: p, initial_variance: vec![1.0 / 0.3; n] };
    // One undamped step from Θ̄ is Gauss-Newton on (JᵀJ + P⁻¹) δ = −Jᵀr.
    let j = model.window_jacobian(&problem.initial_state, &problem.inputs).unwrap().d_theta;
    let r = residuals(&model, &problem);
    let expected = -((j.transpose() * &j + &m).cholesky().unwrap().solve(&(j.transpose() * &r)));
    let start = DVector::from_column_slice(model.params());
    let one = SolverSettings { max_iterations: 1, initial_damping: 0.0, ..SolverSettings::default() };
    let outcome = solve_with_arrival_cost(&one, &mut model, &problem, &arrival).unwrap();
    assert!(outcome.cost_after < outcome.cost_before, "{outcome:?}");
    let step = DVector::from_vec(outcome.theta.clone()) - &start;
    assert!((&step - &expected).amax() <= 1e-8 * (1.0 + expected.amax()));
    // A full solve ends where the gradient Jᵀr + P⁻¹(Θ − Θ̄), computed densely, vanishes.
    model.set_params(start.as_slice()).unwrap();
    let settings = SolverSettings { max_iterations: 200, cost_tolerance: 1e-14, ..SolverSettings::default() };
    let outcome = solve_with_arrival_cost(&settings, &mut model, &problem, &arrival).unwrap();
    let j = model.window_jacobian(&problem.initial_state, &problem.inputs).unwrap().d_theta;
    let d = DVector::from_vec(outcome.theta.clone()) - &start;
    let gradient = j.transpose() * residuals(&model, &problem) + &m * &d;
    let initial_gradient = (j.transpose() * &r).amax();
    assert!(gradient.amax() < 1e-5 * initial_gradient, "{} vs {initial_gradient}", gradient.amax());
    let dense_cost = residuals(&model, &problem).norm_squared() + d.dot(&(&m * &d));
    assert!((dense_cost - outcome.cost_after).abs() < 1e-10 * dense_cost);
}

#[test]
fn with_the_covariance_at_i_over_mu_it_is_the_scalar_prior() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 21, 3);
    let mut model = lstm(3, 2);
    let mu = 0.4;
    let problem = window_problem(&model, &samples, mu);
    let start = model.params().to_vec();
    let settings = SolverSettings::default();
    let scalar = LevenbergMarquardt::new(settings.clone()).solve(&mut model, &problem, &start).unwrap();
    model.set_params(&start).unwrap();
    let arrival = ArrivalCost::new(model.n_params(), mu);
    let full = solve_with_arrival_cost(&settings, &mut model, &problem, &arrival).unwrap();
    assert_eq!(full.iterations, scalar.iterations);
    let gap = full.theta.iter().zip(&scalar.theta).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(gap < 1e-9, "{gap}");
    assert!((full.cost_after - scalar.cost_after).abs() < 1e-10 * scalar.cost_after);
}

fn arrival_adapter() -> Adapter {
    let prior = PriorWeighting::ArrivalCost {
        forgetting: 0.98,
        process_noise: 0.01,
        relaxation: 0.05,
        readout_scale: 5.0,
    };
    let config = AdapterConfig { horizon: 10, mu: 0.5, prior, warmup: 20, ..AdapterConfig::paper() };
    Adapter::new(lstm(3, 2), identity(), config).unwrap()
}

#[test]
fn the_arrival_cost_survives_a_checkpoint_bit_for_bit() {
    let teacher = lstm(3, 1);
    let samples = teacher_samples(&teacher, 400, 5);
    let mut straight = arrival_adapter();
    let expected: Vec<_> =
        samples.iter().filter_map(|s| straight.push(s).unwrap()).map(|u| (u.version, u.theta)).collect();
    assert!(expected.len() > 20);
    let mut first = arrival_adapter();
    let mut got: Vec<_> =
        samples[..233].iter().filter_map(|s| first.push(s).unwrap()).map(|u| (u.version, u.theta)).collect();
    let checkpoint = first.checkpoint();
    let n = first.model().n_params();
    let mut initial = ArrivalCost::new(n, 0.5).covariance;
    // The readout, U_y (4 × 3) and b_y, starts with five times the variance.
    for i in n - 16..n {
        initial[(i, i)] *= 5.0;
    }
    assert_eq!(arrival_adapter().checkpoint().arrival_covariance.unwrap(), initial.as_slice());
    let p = checkpoint.arrival_covariance.clone().unwrap();
    assert!(p.iter().zip(initial.iter()).any(|(a, b)| a != b), "the covariance never moved");
    let text = serde_json::to_string(&checkpoint).unwrap();
    let mut resumed = arrival_adapter();
    resumed.restore(&serde_json::from_str(&text).unwrap()).unwrap();
    got.extend(samples[233..].iter().filter_map(|s| resumed.push(s).unwrap()).map(|u| (u.version, u.theta)));
    assert_eq!(got, expected);
    let mut bad = first.checkpoint();
    bad.arrival_covariance.as_mut().unwrap().pop();
    assert!(resumed.restore(&bad).is_err());
    bad.arrival_covariance = None;
    assert!(resumed.restore(&bad).is_err());
    let invalid = PriorWeighting::ArrivalCost {
        forgetting: 1.0,
        process_noise: 0.0,
        relaxation: 1.0,
        readout_scale: 1.0,
    };
    assert!(AdapterConfig { prior: invalid, ..AdapterConfig::paper() }.validate().is_err());
}
