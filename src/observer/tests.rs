use super::lstm_gain::model_det_i_minus_a;
use super::*;
use crate::model_file::ModelFile;
use crate::models::{AnyModel, EsnConfig, Family, ModelConfig, RecurrentModel};
use crate::rng::Rng;

fn shipped(text: &str) -> AnyModel {
    ModelFile::from_json(text).expect("shipped model file").model
}

fn shipped_lstm() -> AnyModel {
    shipped(include_str!("../../models/lstm.json"))
}

fn shipped_gru() -> AnyModel {
    shipped(include_str!("../../models/gru.json"))
}

/// An ESN with a random readout, so its outputs depend on the state.
fn random_esn(units: usize) -> AnyModel {
    let config = EsnConfig { units, ..EsnConfig::default() };
    let mut model = AnyModel::new(ModelConfig::Esn(config), 6, 4, 3).unwrap();
    let mut rng = Rng::new(11);
    let scale = 1.0 / (units as f64).sqrt();
    let theta: Vec<f64> = (0..model.n_params()).map(|_| rng.uniform_in(-scale, scale) * 3.0).collect();
    model.set_params(&theta).unwrap();
    model
}

fn random_lstm(seed: u64) -> AnyModel {
    AnyModel::new(ModelConfig::default_for(Family::Lstm), 6, 4, seed).unwrap()
}

fn inputs(samples: usize, nu: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    let mut level = vec![0.0; nu];
    for k in 0..samples {
        if k % 17 == 0 {
            level.iter_mut().for_each(|v| *v = rng.uniform_in(-1.0, 1.0));
        }
        out.extend_from_slice(&level);
    }
    out
}

#[test]
fn open_loop_follows_the_simulation() {
    let model = shipped_gru();
    let u = inputs(200, 6, 1);
    let sim = model.simulate(&model.initial_state(), &u).unwrap();
    let mut estimator = OpenLoop::new(&model);
    for uk in u.chunks_exact(6) {
        estimator.update(&model, uk, &[f64::NAN; 4]);
    }
    assert_eq!(estimator.state(), &sim.final_state[..]);
}

#[test]
fn gate_observer_without_gains_is_the_model() {
    for model in [shipped_lstm(), random_lstm(2)] {
        let mut observer = LstmGateObserver::with_gains(&model, LstmGains::zeros(10, 4)).unwrap();
        let u = inputs(300, 6, 2);
        let mut x = model.initial_state();
        let mut next = vec![0.0; 20];
        for uk in u.chunks_exact(6) {
            observer.update(&model, uk, &[0.3, -0.2, 0.9, 0.1]);
            model.step(&x, uk, &mut next);
            std::mem::swap(&mut x, &mut next);
            for (a, b) in observer.state().iter().zip(&x) {
                assert!((a - b).abs() < 1e-12, "{a} vs {b}");
            }
        }
    }
}

#[test]
fn bound_without_gains_is_the_model_certificate() {
    for model in [shipped_lstm(), random_lstm(1), random_lstm(9)] {
        let residual = model.stability_residual().unwrap();
        let det = model_det_i_minus_a(&model);
        assert!((det + residual).abs() < 1e-9 * (1.0 + residual.abs()), "{det} vs {residual}");
        let bound = observer_bound(&model, &LstmGains::zeros(10, 4)).unwrap();
        assert!((bound.rho - bound.model_rho).abs() < 1e-15);
        // ρ < 1 exactly when the model's sufficient condition holds (σ̄_f < 1 always).
        assert_eq!(bound.rho < 1.0, residual < 0.0, "rho {} residual {residual}", bound.rho);
    }
}

/// Central-difference check of `state_jacobians`, which the Kalman estimators linearise with.
#[test]
fn state_jacobians_match_finite_differences() {
    for model in [shipped_lstm(), shipped_gru(), random_esn(30)] {
        let (nx, nu, ny) = (model.n_states(), model.n_inputs(), model.n_outputs());
        let u = [0.3, -0.5, 0.8, 0.1, -0.9, 0.4];
        let mut x = model.initial_state();
        let mut next = vec![0.0; nx];
        for uk in inputs(40, nu, 4).chunks_exact(nu) {
            model.step(&x, uk, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        let jac = model.state_jacobians(&x, &u).unwrap();
        let eps = 1e-6;
        let (mut plus, mut minus) = (vec![0.0; nx], vec![0.0; nx]);
        let (mut y_plus, mut y_minus) = (vec![0.0; ny], vec![0.0; ny]);
        for j in 0..nx {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[j] += eps;
            xm[j] -= eps;
            model.step(&xp, &u, &mut plus);
            model.step(&xm, &u, &mut minus);
            model.output(&xp, &u, &mut y_plus);
            model.output(&xm, &u, &mut y_minus);
            for i in 0..nx {
                let fd = (plus[i] - minus[i]) / (2.0 * eps);
                assert!(
                    (fd - jac.a[(i, j)]).abs() < 1e-6,
                    "{} a[{i},{j}]: {fd} vs {}",
                    model.family(),
                    jac.a[(i, j)]
                );
            }
            for i in 0..ny {
                let fd = (y_plus[i] - y_minus[i]) / (2.0 * eps);
                assert!(
                    (fd - jac.c[(i, j)]).abs() < 1e-6,
                    "{} c[{i},{j}]: {fd} vs {}",
                    model.family(),
                    jac.c[(i, j)]
                );
            }
        }
    }
}

/// The Kalman-matched design's hand-written gate sensitivities against the observer itself:
/// a gain with one non-zero entry and an output error ε in that output move unit i's next
/// state by ε times the column of the sensitivity matrix.
#[test]
fn gate_sensitivities_match_finite_differences() {
    use super::lstm_gain::gate_sensitivities;
    let model = shipped_lstm();
    let u = [0.2, -0.7, 0.5, 0.9, -0.1, 0.3];
    let mut observer = OpenLoop::new(&model);
    for uk in inputs(60, 6, 8).chunks_exact(6) {
        observer.update(&model, uk, &[0.0; 4]);
    }
    let x = observer.state().to_vec();
    let mut y_hat = [0.0; 4];
    model.output(&x, &u, &mut y_hat);
    let eps = 1e-6;
    let (nh, ny, j) = (10, 4, 2);
    for i in 0..nh {
        let m = gate_sensitivities(&super::lstm_gain::LstmView::of(&model, "test").unwrap(), &x, &u, i);
        for gate in 0..3 {
            let mut gains = LstmGains::zeros(nh, ny);
            let l = match gate {
                0 => &mut gains.l_f,
                1 => &mut gains.l_i,
                _ => &mut gains.l_o,
            };
            l[i * ny + j] = 1.0;
            let mut next = [vec![0.0; 2 * nh], vec![0.0; 2 * nh]];
            for (n, sign) in next.iter_mut().zip([1.0, -1.0]) {
                let mut y = y_hat;
                y[j] += sign * eps;
                let mut o = LstmGateObserver::with_gains(&model, gains.clone()).unwrap();
                o.set_state(&x);
                o.update(&model, &u, &y);
                n.copy_from_slice(o.state());
            }
            let dc = (next[0][i] - next[1][i]) / (2.0 * eps);
            let dh = (next[0][nh + i] - next[1][nh + i]) / (2.0 * eps);
            assert!((dc - m[(0, gate)]).abs() < 1e-7, "unit {i} gate {gate}: dc {dc} vs {}", m[(0, gate)]);
            assert!((dh - m[(1, gate)]).abs() < 1e-7, "unit {i} gate {gate}: dh {dh} vs {}", m[(1, gate)]);
        }
    }
}

#[test]
fn bound_design_improves_the_bound_and_is_reproducible() {
    for model in [shipped_lstm(), random_lstm(1), random_lstm(4)] {
        let design = LstmGainDesign { evaluations: 500, ..LstmGainDesign::default() };
        let a = LstmGateObserver::new(&model, &design).unwrap();
        let b = LstmGateObserver::new(&model, &design).unwrap();
        assert_eq!(a.gains(), b.gains());
        let bound = a.bound();
        assert!(bound.rho <= bound.model_rho, "{bound:?}");
        assert_eq!(bound.model_rho, observer_bound(&model, &LstmGains::zeros(10, 4)).unwrap().rho);
        assert_eq!(bound.rho, observer_bound(&model, a.gains()).unwrap().rho);
        assert_eq!(bound.holds(), bound.rho < 1.0);
    }
    // The shipped model's certificate is far from holding, and the observer's stays so too.
    let bound = *LstmGateObserver::new(&shipped_lstm(), &LstmGainDesign::default()).unwrap().bound();
    assert!(bound.model_rho > 100.0 && !bound.holds(), "{bound:?}");
}

/// The steady-state gain is the fixed point of the EKF's covariance recursion at the operating
/// point, and stabilises the linearisation there.
#[test]
fn steady_state_gain_is_the_ekf_limit_at_the_operating_point() {
    for model in [shipped_lstm(), shipped_gru()] {
        let settings = KalmanSettings::default();
        let u = [0.0; 6];
        let steady = SteadyStateKalman::design(&model, &settings, &u).unwrap();
        // Exact measurements of the model's own trajectory from the same initial state: the
        // EKF's estimate is the trajectory, which settles at the operating point.
        let mut ekf = Ekf::new(&model, &settings).unwrap();
        let mut x = model.initial_state();
        let mut next = vec![0.0; x.len()];
        let mut y = [0.0; 4];
        for _ in 0..3000 {
            model.output(&x, &u, &mut y);
            ekf.update(&model, &u, &y);
            model.step(&x, &u, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        let x_op = settle(&model, &u, 500);
        let jac = model.state_jacobians(&x_op, &u).unwrap();
        let p = ekf.covariance();
        let mut s = &jac.c * p * jac.c.transpose();
        for i in 0..4 {
            s[(i, i)] += settings.measurement_noise;
        }
        let k = &jac.a * p * jac.c.transpose() * s.try_inverse().unwrap();
        let diff = (&k - steady.gain()).norm() / steady.gain().norm();
        assert!(diff < 1e-6, "{}: relative gain difference {diff}", model.family());
        let closed = &jac.a - steady.gain() * &jac.c;
        let radius = closed.complex_eigenvalues().iter().map(|e| e.norm()).fold(0.0, f64::max);
        let open = jac.a.complex_eigenvalues().iter().map(|e| e.norm()).fold(0.0, f64::max);
        assert!(
            radius < 1.0 && radius <= open + 1e-12,
            "{}: closed loop {radius}, open {open}",
            model.family()
        );
    }
}

fn all_estimators(model: &AnyModel) -> Vec<AnyEstimator> {
    let configs = [
        EstimatorConfig::OpenLoop,
        EstimatorConfig::LstmGates(LstmGainDesign { evaluations: 200, ..LstmGainDesign::default() }),
        EstimatorConfig::LstmGates(LstmGainDesign::match_kalman()),
        EstimatorConfig::Kalman(KalmanConfig { mode: KalmanMode::Extended, ..KalmanConfig::default() }),
        EstimatorConfig::Kalman(KalmanConfig { mode: KalmanMode::SteadyState, ..KalmanConfig::default() }),
    ];
    configs.iter().filter(|c| c.applies_to(model.family())).map(|c| c.build(model).unwrap()).collect()
}

/// Long runs with outliers, missing (NaN) measurements and inputs at the range ends stay
/// finite, and the EKF's covariance with them.
#[test]
fn long_runs_stay_finite() {
    for model in [shipped_lstm(), shipped_gru(), random_esn(30)] {
        let mut estimators = all_estimators(&model);
        let mut rng = Rng::new(5);
        let u = inputs(20_000, 6, 9);
        for (k, uk) in u.chunks_exact(6).enumerate() {
            let y: Vec<f64> = match k % 997 {
                0 => vec![f64::NAN; 4],
                1 => vec![1e6, -1e6, 1e3, 0.0],
                _ => (0..4).map(|_| rng.uniform_in(-1.5, 1.5)).collect(),
            };
            for e in &mut estimators {
                e.update(&model, uk, &y);
            }
        }
        for e in &estimators {
            assert!(
                e.state().iter().all(|v| v.is_finite() && v.abs() < 1e3),
                "{} {}",
                model.family(),
                e.name()
            );
            if let AnyEstimator::Ekf(ekf) = e {
                assert!(ekf.covariance().iter().all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn estimators_are_deterministic() {
    let model = shipped_lstm();
    let u = inputs(500, 6, 3);
    let run = || {
        let mut estimators = all_estimators(&model);
        let mut trace = Vec::new();
        for uk in u.chunks_exact(6) {
            for e in &mut estimators {
                e.update(&model, uk, &[0.2, -0.1, 0.4, 0.0]);
                trace.extend_from_slice(e.state());
            }
        }
        trace
    };
    assert_eq!(run(), run());
    let config =
        ComparisonConfig { samples: 200, windows: vec![[0, 200]], trials: 2, ..ComparisonConfig::default() };
    let plants = [shipped_lstm(), shipped_gru()];
    assert_eq!(compare_estimators(&plants, &config).unwrap(), compare_estimators(&plants, &config).unwrap());
}

#[test]
fn weight_updates_are_followed() {
    let mut model = shipped_lstm();
    let u = inputs(100, 6, 6);
    let mut estimators = all_estimators(&model);
    for uk in u.chunks_exact(6) {
        for e in &mut estimators {
            e.update(&model, uk, &[0.1; 4]);
        }
    }
    let before: Vec<Vec<f64>> = estimators.iter().map(|e| e.state().to_vec()).collect();
    let theta: Vec<f64> = model.params().iter().map(|t| t * 1.02).collect();
    model.set_params(&theta).unwrap();
    for (e, x) in estimators.iter_mut().zip(&before) {
        e.weights_changed(&model);
        assert_eq!(e.state(), &x[..], "{}: the estimate is kept", e.name());
        match e {
            AnyEstimator::LstmGates(o) => {
                assert_eq!(o.bound().rho, observer_bound(&model, o.gains()).unwrap().rho);
            }
            AnyEstimator::SteadyStateKalman(k) => {
                let fresh = SteadyStateKalman::design(&model, &KalmanSettings::default(), &[0.0; 6]).unwrap();
                assert_eq!(k.gain(), fresh.gain());
            }
            _ => {}
        }
    }
    // The next step uses the new weights: open loop is exactly the new model's step.
    let mut expected = vec![0.0; 20];
    model.step(&before[0], &u[..6], &mut expected);
    estimators[0].update(&model, &u[..6], &[0.1; 4]);
    assert_eq!(estimators[0].state(), &expected[..]);
    // After a reset every estimate is back at the initial state.
    for e in &mut estimators {
        e.reset(&model);
        assert_eq!(e.state(), &model.initial_state()[..]);
    }
}

#[test]
fn settings_are_checked() {
    let gru = shipped_gru();
    assert!(matches!(
        LstmGateObserver::new(&gru, &LstmGainDesign::default()),
        Err(ObserverError::WrongFamily { family: Family::Gru, .. })
    ));
    assert!(!EstimatorConfig::LstmGates(LstmGainDesign::default()).applies_to(Family::Gru));
    let bad = KalmanSettings { process_noise: -1.0, ..KalmanSettings::default() };
    assert!(matches!(Ekf::new(&gru, &bad), Err(ObserverError::InvalidSettings(_))));
    assert!(SteadyStateKalman::design(&gru, &KalmanSettings::default(), &[0.0; 5]).is_err());
    let lstm = shipped_lstm();
    assert!(LstmGateObserver::with_gains(&lstm, LstmGains::zeros(9, 4)).is_err());
    let config = ComparisonConfig { windows: vec![[10, 5]], ..ComparisonConfig::default() };
    assert!(compare_estimators(&[lstm], &config).is_err());
}

#[test]
fn configurations_serialise() {
    let text = r#"[{"kind": "open_loop"}, {"kind": "lstm_gates", "evaluations": 10},
        {"kind": "lstm_gates", "method": "match_kalman"},
        {"kind": "kalman", "mode": "steady_state", "noise": {"process_noise": 0.01}}]"#;
    let configs: Vec<EstimatorConfig> = serde_json::from_str(text).unwrap();
    assert_eq!(configs[0], EstimatorConfig::OpenLoop);
    assert_eq!(
        configs[1],
        EstimatorConfig::LstmGates(LstmGainDesign { evaluations: 10, ..LstmGainDesign::default() })
    );
    assert_eq!(configs[2], EstimatorConfig::LstmGates(LstmGainDesign::match_kalman()));
    let EstimatorConfig::Kalman(k) = &configs[3] else { panic!("{configs:?}") };
    assert_eq!(
        (k.mode, k.noise.process_noise, k.noise.measurement_noise),
        (KalmanMode::SteadyState, 0.01, 1e-2)
    );
    let back: Vec<EstimatorConfig> = serde_json::from_str(&serde_json::to_string(&configs).unwrap()).unwrap();
    assert_eq!(back, configs);
    assert!(serde_json::from_str::<EstimatorConfig>(r#"{"kind": "kalman", "gain": 1}"#).is_err());

    let config =
        ComparisonConfig { samples: 100, windows: vec![[0, 100]], trials: 1, ..ComparisonConfig::default() };
    let report = compare_estimators(&[shipped_gru()], &config).unwrap();
    let json = serde_json::to_string(&report).unwrap();
    assert_eq!(serde_json::from_str::<ComparisonReport>(&json).unwrap(), report);
    assert_eq!(report.table().lines().count(), 1 + report.cases.len());
}

/// The realistic case for adaptation: the estimator's model differs slightly from the plant.
/// After the initial transient (samples 200-1000) the observers track the plant's outputs far
/// better than the open-loop model, and for the LSTM its state too. For the GRU the state gain
/// is small, and for the ESN, whose reservoir forgets its initial state within a few samples,
/// the error is the model's one-step error and no estimator removes it: there the observers
/// are only asserted not to be worse.
#[test]
fn observers_beat_open_loop_with_model_mismatch() {
    let config = ComparisonConfig { mismatch: vec![0.05], ..ComparisonConfig::default() };
    let report = compare_estimators(&[shipped_lstm(), shipped_gru(), random_esn(100)], &config).unwrap();
    let late = |family, estimator: &str| {
        let case = report.find(family, 0.05, estimator).unwrap_or_else(|| panic!("{family} {estimator}"));
        let w = case.windows[2];
        assert_eq!((w.start, w.end), (200, 1000));
        (w.state_rms, w.output_rms)
    };
    let early = |family, estimator: &str| report.find(family, 0.05, estimator).unwrap().windows[0].output_rms;
    let (lstm_x, lstm_y) = late(Family::Lstm, "open_loop");
    for estimator in ["ekf", "steady_kalman", "lstm_gates_kf"] {
        let (x, y) = late(Family::Lstm, estimator);
        assert!(x < 0.9 * lstm_x, "lstm {estimator}: state {x} vs open loop {lstm_x}");
        assert!(y < 0.6 * lstm_y, "lstm {estimator}: output {y} vs open loop {lstm_y}");
        assert!(early(Family::Lstm, estimator) < 0.7 * early(Family::Lstm, "open_loop"));
    }
    // The bound-designed gains barely inject (the bound is loose), but do not hurt.
    let (x, y) = late(Family::Lstm, "lstm_gates");
    assert!(x <= lstm_x && y <= lstm_y, "lstm gates: {x} {y} vs {lstm_x} {lstm_y}");
    let (gru_x, gru_y) = late(Family::Gru, "open_loop");
    for estimator in ["ekf", "steady_kalman"] {
        let (x, y) = late(Family::Gru, estimator);
        assert!(x < gru_x && y < 0.5 * gru_y, "gru {estimator}: {x} {y} vs {gru_x} {gru_y}");
        assert!(early(Family::Gru, estimator) < 0.7 * early(Family::Gru, "open_loop"));
    }
    let (esn_x, esn_y) = late(Family::Esn, "open_loop");
    let (x, y) = late(Family::Esn, "steady_kalman");
    assert!(x <= esn_x * 1.01 && y <= esn_y * 1.01, "esn: {x} {y} vs {esn_x} {esn_y}");
}
