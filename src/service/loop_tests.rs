//! The closed loop's two cores, wired to each other without a network: the controller's
//! commands drive the simulated plant; bad commands, samples and weights are refused and
//! counted.

use super::*;
use crate::experiment::closed_loop::ControlScenario;
use crate::messages::{encode, ControllerMetrics, IoSample, PlantCommand, Weights};
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;

fn scenario(seconds: f64) -> ControlScenario {
    let mut s = ControlScenario::from_toml(include_str!("../../scenarios/control/reactor2.toml")).unwrap();
    s.plant.duration_s = seconds;
    s
}

fn model() -> ModelFile {
    ModelFile::from_json(include_str!("../../models/lstm.json")).unwrap()
}

fn weights(version: u64, theta: Vec<f64>, accepted: bool) -> Weights {
    Weights {
        version,
        seq_end: version * 10,
        t: version as f64,
        model: "lstm".into(),
        theta,
        cost_before: None,
        cost_after: None,
        iterations: 1,
        termination: None,
        solve_ms: 0.5,
        accepted,
        guarded: false,
        candidate: None,
    }
}

fn command_of(io: &IoSample, inputs: &[(&str, f64)]) -> Vec<u8> {
    let c = PlantCommand {
        seq: io.seq,
        t: io.t + 0.1,
        inputs: inputs.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
        version: 0,
        solve_ms: 0.3,
        status: "converged".into(),
        run: io.run,
    };
    encode(&c).unwrap()
}

#[test]
fn the_controllers_commands_drive_the_plant_to_its_setpoints_within_the_limits() {
    let s = scenario(30.0);
    let mut sim = LoopSimCore::new(&s).with_run(7);
    let mut mpc = MpcCore::new(&model(), s.clone()).unwrap();
    let limits: Vec<(f64, f64, f64)> = mpc.controller().setup().limits();
    let mv = mpc.controller().setup().manipulated_indices();
    let mut last: Option<Vec<f64>> = None;
    let mut samples = Vec::new();
    while let Some((io, _)) = sim.next_sample() {
        let applied: Vec<f64> = mv.iter().map(|&i| io.u[i]).collect();
        if let Some(last) = &last {
            for (m, (min, max, rate)) in limits.iter().enumerate() {
                let v = applied[m];
                assert!(v >= *min && v <= *max && (v - last[m]).abs() <= *rate, "{}: {v}", io.seq);
            }
        }
        let command = mpc.handle_io(&encode(&io).unwrap()).unwrap();
        assert_eq!((command.seq, command.run), (io.seq, Some(7)));
        sim.command(&encode(&command).unwrap()).unwrap();
        last = Some(applied);
        samples.push(io);
    }
    assert_eq!(samples.len(), 300);
    let c = sim.counters();
    assert_eq!((c.applied, c.missing, c.late), (300, 0, 0));
    // The commands moved the plant: F20 left its initial value, and from 25 s on xA2 (the
    // measured output, with the scenario's noise of σ 0.0005) is near its setpoint.
    let f20 = mv[0];
    assert!(samples.iter().any(|io| (io.u[f20] - 5.0).abs() > 0.01));
    let reference = s.setpoint_at(29.0)[0];
    let late: Vec<&IoSample> = samples.iter().filter(|io| io.t >= 25.0).collect();
    let mean = late.iter().map(|io| io.y[1]).sum::<f64>() / late.len() as f64;
    assert!((mean - reference).abs() < 0.002, "xA2 {mean} against {reference}");
    let m: ControllerMetrics = mpc.metrics(1.0, None, 300);
    assert_eq!((m.samples_used, m.held, m.last_seq), (300, 0, Some(299)));
}

#[test]
fn the_simulator_holds_the_last_command_and_refuses_bad_ones() {
    let s = scenario(2.0);
    let mut sim = LoopSimCore::new(&s).with_run(1);
    let (io0, _) = sim.next_sample().unwrap();
    for bad in [
        command_of(&io0, &[("F20", 6.0)]),
        command_of(&io0, &[("F20", 6.0), ("Q2", 1.0), ("H1", 2.0)]),
        command_of(&io0, &[("F20", 6.0), ("Q2", 1.0)]).replace_range_json("6.0", "NaN"),
        encode(&PlantCommand {
            run: Some(2),
            ..decode_command(&command_of(&io0, &[("F20", 6.0), ("Q2", 1.0)]))
        })
        .unwrap(),
        encode(&PlantCommand { seq: 5, ..decode_command(&command_of(&io0, &[("F20", 6.0), ("Q2", 1.0)])) })
            .unwrap(),
        b"{\"seq\": 0}".to_vec(),
    ] {
        assert!(sim.command(&bad).is_err());
    }
    let r = sim.counters().refused;
    assert_eq!((r.dimension, r.non_finite, r.other_run, r.malformed), (2, 1, 2, 1));
    sim.command(&command_of(&io0, &[("F20", 6.0), ("Q2", 10.0)])).unwrap();
    let again = sim.command(&command_of(&io0, &[("F20", 6.5), ("Q2", 10.0)])).unwrap_err();
    assert_eq!(again.reason, "late");
    let (io1, _) = sim.next_sample().unwrap();
    let (f20, q2) = (4, 5);
    assert_eq!((io1.u[f20], io1.u[q2]), (6.0, 10.0));
    // No command answers sample 1: sample 2 holds the last one, and is counted missing.
    let (io2, _) = sim.next_sample().unwrap();
    assert_eq!((io2.u[f20], io2.u[q2]), (6.0, 10.0));
    assert_eq!(sim.counters().missing, 1);
    // The answer to sample 1 now comes too late.
    assert_eq!(sim.command(&command_of(&io1, &[("F20", 3.0), ("Q2", 0.0)])).unwrap_err().reason, "late");
    let m = sim.metrics(0.5);
    assert_eq!((m.commands_applied, m.commands_late, m.commands_missing, m.last_seq), (1, 2, 1, Some(2)));
}

fn decode_command(bytes: &[u8]) -> PlantCommand {
    crate::messages::decode(bytes).unwrap()
}

trait ReplaceJson {
    fn replace_range_json(self, from: &str, to: &str) -> Vec<u8>;
}

impl ReplaceJson for Vec<u8> {
    fn replace_range_json(self, from: &str, to: &str) -> Vec<u8> {
        String::from_utf8(self).unwrap().replacen(from, to, 1).into_bytes()
    }
}

#[test]
fn the_controller_refuses_bad_samples_and_weights_and_takes_a_good_version_at_its_next_step() {
    let s = scenario(2.0);
    let file = model();
    let theta = file.model.params().to_vec();
    let mut mpc = MpcCore::new(&file, s.clone()).unwrap();
    let mut sim = LoopSimCore::new(&s);
    let (io0, _) = sim.next_sample().unwrap();
    let good = encode(&io0).unwrap();
    let mut short = io0.clone();
    short.u.pop();
    for bad in [
        encode(&short).unwrap(),
        String::from_utf8(good.clone()).unwrap().replacen("\"y\":[", "\"y\":[NaN,", 1).into_bytes(),
    ] {
        assert!(mpc.handle_io(&bad).is_err());
    }
    assert_eq!(mpc.handle_io(&good).unwrap().version, 0);
    assert_eq!(mpc.handle_io(&good).unwrap_err().reason, "duplicate");
    let r = mpc.counters().rejected;
    assert_eq!((r.dimension, r.non_finite, r.duplicate), (1, 1, 1));

    let moved: Vec<f64> = theta.iter().map(|v| v * 1.001).collect();
    let bad_weights = [
        encode(&weights(3, theta[1..].to_vec(), true)).unwrap(),
        String::from_utf8(encode(&weights(3, theta.clone(), true)).unwrap())
            .unwrap()
            .replacen("\"theta\":[", "\"theta\":[NaN,", 1)
            .into_bytes(),
        encode(&weights(3, moved.clone(), false)).unwrap(),
        encode(&Weights { model: "gru".into(), ..weights(3, moved.clone(), true) }).unwrap(),
    ];
    for bad in &bad_weights {
        assert!(mpc.handle_weights(bad, false).is_err());
    }
    assert_eq!(mpc.handle_weights(&encode(&weights(3, moved.clone(), true)).unwrap(), false), Ok(Some(3)));
    assert_eq!(
        mpc.handle_weights(&encode(&weights(2, moved.clone(), true)).unwrap(), false).unwrap_err().reason,
        "old"
    );
    let w = mpc.counters().weights_refused;
    assert_eq!((w.dimension, w.non_finite, w.not_accepted, w.malformed, w.old), (1, 1, 1, 1, 1));
    // Version 3 goes into force at the next step, not before.
    assert_eq!(mpc.controller().version(), 0);
    let (io1, _) = sim.next_sample().unwrap();
    let command = mpc.handle_io(&encode(&io1).unwrap()).unwrap();
    assert_eq!(command.version, 3);
    assert_eq!(mpc.controller().model().params(), moved.as_slice());
    // The latest answer's Θ is in force at the adapter even if its last update was refused.
    assert_eq!(mpc.handle_weights(&encode(&weights(4, theta, false)).unwrap(), true), Ok(Some(4)));
    assert_eq!(mpc.metrics(0.0, None, 2).weights_received, 7);
}
