//! Tests of the controller on small networks whose plant is a network too.

use super::*;
use crate::data::Normalisation;
use crate::models::{AnyModel, Gru, GruConfig, Lstm, LstmConfig, RecurrentModel};
use crate::observer::EstimatorConfig;
use crate::signals::{Signal, Signals};

fn signal(name: &str) -> Signal {
    Signal { name: name.into(), unit: String::new(), min: None, max: None }
}

/// Three inputs (u0 and u1 manipulated, d measured) and two outputs, in units that the identity
/// normalisation maps to themselves.
fn plant_signals() -> (Signals, Normalisation) {
    let signals = Signals {
        name: "test".into(),
        tau: 1.0,
        time_column: None,
        inputs: vec![signal("u0"), signal("u1"), signal("d")],
        outputs: vec![signal("y0"), signal("y1")],
    };
    let n = Normalisation {
        input_min: vec![-1.0; 3],
        input_max: vec![1.0; 3],
        output_min: vec![-1.0; 2],
        output_max: vec![1.0; 2],
    };
    (signals, n)
}

fn lstm(seed: u64) -> AnyModel {
    Lstm::new(LstmConfig { hidden: 4 }, 3, 2, seed).unwrap().into()
}

fn config(horizon: usize, moves: usize) -> ControlConfig {
    ControlConfig::from_toml(&format!(
        r#"
        horizon = {horizon}
        moves = {moves}
        estimator = {{ kind = "open_loop" }}
        [[manipulated]]
        name = "u0"
        min = -0.6
        max = 0.7
        max_rate = 0.15
        move_weight = 0.01
        [[manipulated]]
        name = "u1"
        min = -0.5
        max = 0.5
        max_rate = 0.1
        move_weight = 0.02
        [[controlled]]
        name = "y0"
        [[controlled]]
        name = "y1"
        weight = 0.5
        "#
    ))
    .unwrap()
}

fn setup(config: &ControlConfig) -> ControlSetup {
    let (signals, n) = plant_signals();
    config.validate(&signals, &n).unwrap()
}

/// The state the model settles in under a constant input.
fn settled(model: &AnyModel, u: &[f64], steps: usize) -> Vec<f64> {
    crate::observer::settle(model, u, steps)
}

fn outputs(model: &AnyModel, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; model.n_outputs()];
    model.output(x, &[], &mut y);
    y
}

#[test]
fn sensitivities_match_finite_differences() {
    let gru: AnyModel = Gru::new(GruConfig { hidden: 3 }, 3, 2, 7).unwrap().into();
    for model in [lstm(3), gru] {
        let mut c = config(7, 3);
        c.blocks = Some(vec![1, 2, 4]);
        let s = setup(&c);
        let x0 = settled(&model, &[0.2, -0.1, 0.3], 30);
        let base = [0.1, -0.2, 0.3];
        let problem = MpcProblem::new(&model, &s, &x0, &base, vec![0.1, 0.2]).unwrap();
        let z = [0.1, -0.05, 0.2, 0.05, -0.1, 0.1];
        let (y, sens) = problem.sensitivities(&z).unwrap();
        assert_eq!(y, problem.predict(&z));
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        let mut largest: f64 = 0.0;
        for j in 0..z.len() {
            let (mut plus, mut minus) = (z, z);
            plus[j] += h;
            minus[j] -= h;
            let (yp, ym) = (problem.predict(&plus), problem.predict(&minus));
            for i in 0..y.len() {
                let numeric = (yp[i] - ym[i]) / (2.0 * h);
                worst = worst.max((sens[(i, j)] - numeric).abs());
                largest = largest.max(numeric.abs());
            }
        }
        assert!(largest > 1e-3, "the outputs should respond to the moves");
        assert!(worst < 1e-7 * largest.max(1.0), "{} {worst} of {largest}", model.family());
        // A move that starts after the last sample it could reach has no effect there.
        assert_eq!(sens[(0, 2)], 0.0, "move 1 starts at sample 1 and cannot move y_1");
        assert_ne!(sens[(2, 2)], 0.0);
    }
}

#[test]
fn cost_gradient_of_the_gauss_newton_model_matches_the_cost() {
    let model = lstm(5);
    let s = setup(&config(6, 2));
    let x0 = settled(&model, &[0.0, 0.0, 0.1], 20);
    let base = [0.0, 0.0, 0.1];
    let problem = MpcProblem::new(&model, &s, &x0, &base, vec![0.3, -0.2]).unwrap();
    let z = [0.05, 0.02, -0.03, 0.04];
    let (cost, residual, sens) = problem.linearise(&z).unwrap();
    assert!((cost - problem.cost(&z)).abs() < 1e-14);
    let weights = [0.01, 0.02];
    for j in 0..z.len() {
        let analytic: f64 = 2.0 * (0..residual.len()).map(|i| residual[i] * sens[(i, j)]).sum::<f64>()
            + 2.0 * weights[j % 2] * z[j];
        let (mut plus, mut minus) = (z, z);
        plus[j] += 1e-6;
        minus[j] -= 1e-6;
        let numeric = (problem.cost(&plus) - problem.cost(&minus)) / 2e-6;
        assert!((analytic - numeric).abs() < 1e-6 * numeric.abs().max(1.0), "{j}: {analytic} vs {numeric}");
    }
}

/// Solves with the MPC solver and the pattern search from the same start, and returns both.
fn both(model: &AnyModel, target: Vec<f64>, base: [f64; 3]) -> (Solution, Solution, Constraints) {
    let mut c = config(8, 3);
    c.solver.max_iterations = 100;
    c.solver.tolerance = 1e-12;
    let s = setup(&c);
    let x0 = settled(model, &base, 30);
    let problem = MpcProblem::new(model, &s, &x0, &base, target).unwrap();
    let start = vec![0.0; problem.n_variables()];
    let ours = solve(&problem, &start, &s.solver);
    let reference = pattern_search(&problem, &start, 1e-10, 2_000_000);
    (ours, reference, problem.constraints())
}

#[test]
fn the_solver_agrees_with_a_derivative_free_solve() {
    let model = lstm(11);
    let x = settled(&model, &[0.3, -0.2, 0.1], 200);
    let reachable = outputs(&model, &x);
    // A reachable target, and one far out so that the limits bind.
    for target in [reachable.clone(), vec![reachable[0] + 2.0, reachable[1] - 2.0]] {
        let (ours, reference, constraints) = both(&model, target, [0.0, 0.1, 0.1]);
        assert!(constraints.violation(&ours.z) <= 1e-12);
        assert!(ours.cost < ours.start_cost);
        let gap = (ours.cost - reference.cost) / reference.cost.max(1e-12);
        assert!(gap < 1e-6, "ours {} vs pattern search {} ({:?})", ours.cost, reference.cost, ours.status);
        assert!(gap > -1e-3, "the pattern search should get close: {} vs {}", ours.cost, reference.cost);
    }
}

#[test]
fn far_targets_drive_the_inputs_to_their_limits() {
    let model = lstm(11);
    let x = settled(&model, &[0.3, -0.2, 0.1], 200);
    let y = outputs(&model, &x);
    let (ours, _, constraints) = both(&model, vec![y[0] + 2.0, y[1] - 2.0], [0.0, 0.1, 0.1]);
    // Some constraint binds: the solution lies on the boundary.
    let v = constraints.violation(&ours.z);
    assert!(v.abs() < 1e-9, "largest constraint value {v}");
}

/// A closed loop of the controller on `plant` (a network with an output bias), `steps` long,
/// with the setpoint `reference(k)`; returns the commands and the plant outputs.
fn closed_loop(
    controller: &mut Controller,
    plant: &AnyModel,
    bias: [f64; 2],
    steps: usize,
    reference: impl Fn(usize) -> Vec<f64>,
) -> (Vec<Command>, Vec<Vec<f64>>) {
    let mut x = plant.initial_state();
    let mut next = x.clone();
    let mut u = vec![0.0, 0.0, 0.1];
    let (mut commands, mut ys) = (Vec::new(), Vec::new());
    for k in 0..steps {
        let mut y = outputs(plant, &x);
        y[0] += bias[0];
        y[1] += bias[1];
        let command = controller.step(&u, &y, &reference(k)).unwrap();
        u = command.inputs.clone();
        plant.step(&x, &u, &mut next);
        std::mem::swap(&mut x, &mut next);
        commands.push(command);
        ys.push(y);
    }
    (commands, ys)
}

#[test]
fn limits_hold_exactly_even_with_one_iteration_of_one_qp_step() {
    let model = lstm(11);
    for (iterations, qp) in [(1, 1), (1, 200), (20, 200)] {
        let mut c = config(10, 4);
        c.solver.max_iterations = iterations;
        c.solver.max_qp_iterations = qp;
        let s = setup(&c);
        let limits = s.limits();
        let mut controller = Controller::new(model.clone(), s, &[0.0, 0.0, 0.1]).unwrap();
        let far = |k: usize| if (k / 15) % 2 == 0 { vec![3.0, -3.0] } else { vec![-3.0, 3.0] };
        let (commands, _) = closed_loop(&mut controller, &model, [0.0, 0.0], 90, far);
        let mut last = [0.0, 0.0];
        let mut at_limit = 0;
        for command in &commands {
            for (m, (min, max, rate)) in limits.iter().enumerate() {
                let v = command.manipulated[m];
                assert!(v >= *min && v <= *max, "{v} outside [{min}, {max}]");
                assert!((v - last[m]).abs() <= *rate, "move {} > {rate}", v - last[m]);
                at_limit += usize::from(v == *min || v == *max || (v - last[m]).abs() >= rate * (1.0 - 1e-9));
            }
            last = [command.manipulated[0], command.manipulated[1]];
        }
        assert!(at_limit > 10, "a setpoint this far should drive the inputs to a limit: {at_limit}");
    }
}

#[test]
fn a_failed_step_holds_the_last_command_and_says_why() {
    let model = lstm(11);
    let s = setup(&config(10, 4));
    let mut controller = Controller::new(model.clone(), s, &[0.1, -0.1, 0.1]).unwrap();
    let y = outputs(&model, &model.initial_state());
    let first = controller.step(&[0.0, 0.0, 0.1], &y, &[0.5, 0.5]).unwrap();
    assert!(!first.status.holds());
    assert_ne!(first.manipulated, vec![0.1, -0.1], "the first step should move");
    // A measured disturbance that is not a number: nothing can be predicted.
    let held = controller.step(&[0.0, 0.0, f64::NAN], &y, &[0.5, 0.5]).unwrap();
    assert_eq!(held.status, SolveStatus::Failed(Failure::NonFiniteEstimate));
    assert_eq!(held.manipulated, first.manipulated);
    // A reference that is not a number fails alike.
    let held = controller.step(&[0.0, 0.0, 0.1], &y, &[f64::NAN, 0.5]).unwrap();
    assert!(held.status.holds());
    assert_eq!(held.manipulated, first.manipulated);
    // And wrong lengths are errors, not commands.
    assert!(matches!(controller.step(&[0.0, 0.0], &y, &[0.5, 0.5]), Err(ControlError::Dimension { .. })));
}

#[test]
fn offset_free_action_removes_a_steady_output_bias() {
    let model = lstm(11);
    // The setpoint is the model's output at u_a; the plant adds the bias that the model's
    // output at u_b lacks of it, so the plant reaches the setpoint at u_b, inside the limits.
    let r = outputs(&model, &settled(&model, &[0.3, -0.2, 0.1], 300));
    let at_b = outputs(&model, &settled(&model, &[0.1, 0.1, 0.1], 300));
    let bias = [r[0] - at_b[0], r[1] - at_b[1]];
    assert!(bias[0].abs() > 0.01 || bias[1].abs() > 0.01, "the bias should be felt: {bias:?}");
    let mut errors = Vec::new();
    for offset_free in [true, false] {
        let mut c = config(15, 4);
        c.offset_free = offset_free;
        c.estimator = EstimatorConfig::OpenLoop;
        let mut controller = Controller::new(model.clone(), setup(&c), &[0.0, 0.0, 0.1]).unwrap();
        let (commands, ys) = closed_loop(&mut controller, &model, bias, 400, |_| r.clone());
        let y = ys.last().unwrap();
        errors.push([(y[0] - r[0]).abs(), (y[1] - r[1]).abs()]);
        if offset_free {
            let u = &commands.last().unwrap().manipulated;
            assert!(
                (u[0] - 0.1).abs() < 1e-3 && (u[1] - 0.1).abs() < 1e-3,
                "the loop should settle at u_b: {u:?}"
            );
        }
    }
    let (with, without) = (errors[0], errors[1]);
    assert!(with[0] < 1e-4 && with[1] < 1e-4, "offset-free error {with:?}");
    assert!(
        without[0].max(without[1]) > 0.5 * bias[0].abs().max(bias[1].abs()),
        "without it the bias should show: {without:?}"
    );
}

#[test]
fn weights_are_taken_only_when_accepted_new_and_at_a_step_boundary() {
    let model = lstm(11);
    let mut c = config(10, 4);
    c.swap.check_samples = None;
    let mut controller = Controller::new(model.clone(), setup(&c), &[0.0, 0.0, 0.1]).unwrap();
    let y = outputs(&model, &model.initial_state());
    let mut theta = model.params().to_vec();
    theta[0] += 0.01;
    assert_eq!(controller.offer(1, &theta, false), Offer::NotAccepted);
    assert_eq!(controller.offer(1, &theta[1..], true), Offer::Invalid);
    assert_eq!(controller.offer(1, &theta, true), Offer::Queued);
    assert_eq!(controller.version(), 0, "nothing changes before the next step");
    assert_eq!(controller.offer(2, &theta, true), Offer::Queued);
    let command = controller.step(&[0.0, 0.0, 0.1], &y, &[0.1, 0.1]).unwrap();
    assert_eq!(command.version, 2);
    assert_eq!(controller.model().params(), &theta[..]);
    assert_eq!(controller.offer(2, &theta, true), Offer::Invalid, "not newer than the one in force");
    let mut nan = theta.clone();
    nan[3] = f64::NAN;
    assert_eq!(controller.offer(3, &nan, true), Offer::Invalid);
    let counters = controller.counters();
    assert_eq!(
        (counters.offered, counters.taken, counters.not_accepted, counters.invalid, counters.superseded),
        (6, 1, 1, 3, 1)
    );
}

#[test]
fn the_check_window_refuses_weights_that_explain_the_last_samples_worse() {
    let plant = lstm(11);
    let mut wrong = plant.clone();
    let mut theta = plant.params().to_vec();
    for v in theta.iter_mut().step_by(3) {
        *v *= 1.5;
    }
    wrong.set_params(&theta).unwrap();
    let mut c = config(10, 4);
    c.swap.check_samples = Some(30);
    let mut controller = Controller::new(wrong.clone(), setup(&c), &[0.0, 0.0, 0.1]).unwrap();
    let steps = |k: usize| if (k / 10) % 2 == 0 { vec![0.2, 0.1] } else { vec![-0.1, 0.0] };
    closed_loop(&mut controller, &plant, [0.0, 0.0], 40, steps);
    // The plant's own weights explain the loop's data better than the model in force: taken.
    controller.offer(1, plant.params(), true);
    closed_loop(&mut controller, &plant, [0.0, 0.0], 40, steps);
    assert_eq!(controller.version(), 1);
    // The wrong weights again: refused, the plant's stay in force.
    controller.offer(2, wrong.params(), true);
    closed_loop(&mut controller, &plant, [0.0, 0.0], 1, steps);
    assert_eq!(controller.version(), 1);
    assert_eq!(controller.model().params(), plant.params());
    let counters = controller.counters();
    assert_eq!((counters.taken, counters.worse), (1, 1));
}

#[test]
fn closed_loops_are_deterministic() {
    let model = lstm(11);
    let run = || {
        let mut controller = Controller::new(model.clone(), setup(&config(10, 4)), &[0.0, 0.0, 0.1]).unwrap();
        let (commands, _) = closed_loop(&mut controller, &model, [0.02, 0.0], 30, |_| vec![0.2, -0.1]);
        commands.into_iter().map(|c| c.inputs).collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn control_sections_are_checked_by_name_range_and_shape() {
    let (signals, n) = plant_signals();
    let check = |edit: &dyn Fn(&mut ControlConfig)| {
        let mut c = config(10, 4);
        edit(&mut c);
        c.validate(&signals, &n)
    };
    assert!(check(&|_| ()).is_ok());
    assert_eq!(
        check(&|c| c.manipulated[0].name = "nope".into()),
        Err(ControlError::UnknownInput("nope".into()))
    );
    assert_eq!(check(&|c| c.controlled[1].name = "y0".into()), Err(ControlError::Duplicate("y0".into())));
    assert!(matches!(check(&|c| c.controlled[0].name = "q".into()), Err(ControlError::UnknownOutput(_))));
    assert!(matches!(check(&|c| c.manipulated[0].min = 2.0), Err(ControlError::BadLimits { .. })));
    assert!(matches!(
        check(&|c| c.manipulated[0].max_rate = Some(-1.0)),
        Err(ControlError::BadLimits { .. })
    ));
    assert!(matches!(check(&|c| c.manipulated[1].move_weight = 0.0), Err(ControlError::BadWeight { .. })));
    assert!(matches!(check(&|c| c.moves = 11), Err(ControlError::BadHorizon(_))));
    assert!(matches!(check(&|c| c.blocks = Some(vec![5, 5, 1, 1])), Err(ControlError::BadHorizon(_))));
    assert!(matches!(check(&|c| c.disturbance_filter = 0.0), Err(ControlError::BadSetting(_))));
    assert!(matches!(check(&|c| c.manipulated.clear()), Err(ControlError::Empty(_))));
    let unknown = "horizon = 5\nmoves = 2\nmanipulated = []\ncontrolled = []\nspeed = 3\n";
    assert!(matches!(ControlConfig::from_toml(unknown), Err(ControlError::Format(_))));
    let s = check(&|c| c.blocks = Some(vec![1, 2, 3, 4])).unwrap();
    assert_eq!(s.starts, vec![0, 1, 3, 6]);
    assert_eq!(setup(&config(10, 4)).starts, vec![0, 2, 4, 6]);
    let outside = Controller::new(lstm(1), setup(&config(10, 4)), &[0.9, 0.0, 0.0]);
    assert!(matches!(outside, Err(ControlError::InitialOutOfBounds { .. })));
}
