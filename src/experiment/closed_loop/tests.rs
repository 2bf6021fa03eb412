//! The closed-loop experiment on short runs of the shipped scenarios.

use super::*;
use crate::model_file::ModelFile;
use crate::plant::System;

fn reactor2() -> ControlScenario {
    ControlScenario::from_toml(include_str!("../../../scenarios/control/reactor2.toml")).unwrap()
}

#[test]
fn the_shipped_scenarios_are_valid_and_name_their_plants_signals() {
    let r = reactor2();
    assert_eq!(r.plant.system, System::Reactor2);
    assert_eq!((r.drift_start(), r.drift_end()), (100.0, 200.0));
    let q = ControlScenario::from_toml(include_str!("../../../scenarios/control/quadtank.toml")).unwrap();
    assert_eq!(q.plant.system, System::Quadtank);
    let names: Vec<&str> = q.control.manipulated.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["v1", "v2"]);
}

#[test]
fn schedules_refuse_names_that_are_not_the_plants() {
    let text = include_str!("../../../scenarios/control/reactor2.toml");
    let bad = text.replacen("H1 = 26.0", "F20 = 6.0", 1);
    assert!(
        matches!(ControlScenario::from_toml(&bad), Err(ControlScenarioError::Invalid(_))),
        "a manipulated input is no disturbance"
    );
    let bad = text.replacen("xA2 = 0.518", "H2 = 30.0", 1);
    assert!(matches!(ControlScenario::from_toml(&bad), Err(ControlScenarioError::Invalid(_))));
    let bad = text.replacen("warmup_s = 20.0", "warmup_s = 20.0\nspeed = 1", 1);
    assert!(matches!(ControlScenario::from_toml(&bad), Err(ControlScenarioError::Format(_))));
}

#[test]
fn short_loops_keep_the_limits_and_track() {
    let mut scenario = reactor2();
    scenario.plant.duration_s = 30.0;
    let file = ModelFile::from_json(include_str!("../../../models/lstm.json")).unwrap();
    for run in
        [LoopController::Mpc { file: Box::new(file), adapter: None, offset_free: true }, LoopController::Pi]
    {
        let trace = run_loop(&scenario, &run).unwrap();
        assert_eq!(trace.times.len(), 300);
        assert_eq!(trace.violations, 0);
        assert_eq!(trace.held, 0);
        // From 25 s on (the setpoint at t = 0 held since), xA2 is within 0.002 of it.
        for (k, &t) in trace.times.iter().enumerate().filter(|(_, &t)| t >= 25.0) {
            assert!(
                (trace.outputs[k][0] - trace.reference[k][0]).abs() < 0.002,
                "{t}: {:?}",
                trace.outputs[k]
            );
        }
    }
}
