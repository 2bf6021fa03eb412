use super::*;
use crate::adaptation::{Adapter, AdapterConfig};
use crate::experiment::scenario_samples;
use crate::messages::{encode, IoSample, RejectReason};
use crate::model_file::ModelFile;
use crate::scenario::Scenario;

fn model() -> ModelFile {
    ModelFile::from_json(include_str!("../../models/lstm.json")).unwrap()
}

fn config() -> AdapterConfig {
    AdapterConfig { warmup: 20, ..AdapterConfig::default() }
}

fn short_scenario(seconds: f64) -> Scenario {
    Scenario { duration_s: seconds, ..Scenario::paper() }
}

#[test]
fn sim_core_reproduces_the_scenario_samples() {
    let scenario = short_scenario(30.0);
    let expected = scenario_samples(&scenario);
    let sim = SimCore::new(&scenario);
    assert_eq!(sim.len(), 300);
    let mut n = 0;
    for ((io, truth), want) in sim.zip(&expected) {
        assert_eq!(adapter_sample(&io), *want);
        assert_eq!(truth.seq, io.seq);
        assert_eq!(truth.params.len(), 1);
        n += 1;
    }
    assert_eq!(n, 300);
}

#[test]
fn sim_core_adds_the_scenario_noise_and_reports_the_drift() {
    let mut scenario = Scenario { duration_s: 250.0, ..Scenario::paper() };
    scenario.noise.insert("T2".into(), 0.5);
    let clean = scenario_samples(&Scenario { noise: Default::default(), ..scenario.clone() });
    let noisy: Vec<_> = SimCore::new(&scenario).collect();
    assert!(noisy.iter().zip(&clean).all(|((io, _), c)| io.u == c.u && io.y[0] == c.y[0]));
    assert!(noisy.iter().zip(&clean).any(|((io, _), c)| io.y[3] != c.y[3]));
    // The experiments feed the adapter what the simulator publishes, noise and all.
    assert!(noisy.iter().zip(scenario_samples(&scenario)).all(|((io, _), s)| adapter_sample(io) == s));
    let ka = |k: usize| noisy[k].1.params["kA"];
    assert_eq!(ka(0), 0.336);
    assert!((ka(2499) - 0.326).abs() < 1e-12);
}

#[test]
fn the_core_gives_the_adapters_updates_bit_for_bit() {
    let file = model();
    let samples: Vec<_> = SimCore::new(&short_scenario(20.0)).map(|(io, _)| io).collect();
    let mut core = AdapterCore::new(&file, config()).unwrap();
    let mut plain = Adapter::for_model_file(&file, config()).unwrap();
    let mut n = 0;
    for s in &samples {
        let from_core = core.handle_payload(&encode(s).unwrap()).unwrap();
        let from_plain = plain.push(&adapter_sample(s)).unwrap();
        assert_eq!(from_core.is_some(), from_plain.is_some());
        if let (Some(w), Some(u)) = (from_core, from_plain) {
            assert_eq!(w.version, u.version);
            assert_eq!(w.seq_end, u.seq_end);
            assert!(w.theta.iter().zip(&u.theta).all(|(a, b)| a.to_bits() == b.to_bits()));
            assert_eq!(w.t, s.t);
            assert_eq!(core.latest(), w, "the latest answer is the update as published");
            n += 1;
        }
    }
    // Warm-up on seq 0..19, whose last sample opens the first window: windows end at 29, 39, …, 199.
    assert_eq!(n, 18);
    assert_eq!(core.version(), n as u64);
    let m = core.metrics(1.0, n as u64);
    assert_eq!(m.samples_used, 200);
    assert_eq!(m.windows_solved, n as u64);
    assert!(m.median_solve_ms.is_some());
}

#[test]
fn bad_payloads_are_counted_by_reason_and_change_nothing() {
    let file = model();
    let mut core = AdapterCore::new(&file, config()).unwrap();
    let samples: Vec<_> = SimCore::new(&short_scenario(2.0)).map(|(io, _)| io).collect();
    core.handle_sample(&samples[0]).unwrap();
    core.handle_sample(&samples[1]).unwrap();
    let before = core.checkpoint();
    let bad: [(&[u8], RejectReason); 7] = [
        (b"{", RejectReason::Malformed),
        (br#"{"seq":2,"t":0.2,"u":[1,2,3],"y":[1,2,3,4]}"#, RejectReason::Dimension),
        (br#"{"seq":2,"t":0.2,"u":[1,2,3,4,5,6],"y":[1,2]}"#, RejectReason::Dimension),
        (br#"{"seq":2,"t":0.2,"u":[1,2,3,4,5,NaN],"y":[1,2,3,4]}"#, RejectReason::NonFinite),
        (br#"{"seq":1,"t":0.1,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, RejectReason::Duplicate),
        (br#"{"seq":0,"t":0.0,"u":[1,2,3,4,5,6],"y":[1,2,3,4]}"#, RejectReason::OutOfOrder),
        (b"\xff", RejectReason::Malformed),
    ];
    for (payload, reason) in bad {
        assert_eq!(core.handle_payload(payload).unwrap_err().reason, reason);
    }
    let mut after = core.checkpoint();
    assert_eq!(after.adapter, before.adapter);
    let r = after.counters.rejected;
    assert_eq!((r.malformed, r.dimension, r.non_finite, r.duplicate, r.out_of_order), (2, 2, 1, 1, 1));
    assert_eq!(after.counters.received, 9);
    let mut nan = samples[2].clone();
    nan.y[0] = f64::NAN;
    assert_eq!(core.handle_sample(&nan).unwrap_err().reason, RejectReason::NonFinite);
    after.counters = before.counters;
    assert_eq!(after.counters.used, 2);
}

#[test]
fn a_checkpoint_with_an_open_ended_interval_reads_back_equal() {
    let open = AdapterConfig { adapt_between_s: Some([0.0, f64::INFINITY]), ..config() };
    let mut core = AdapterCore::new(&model(), open.clone()).unwrap();
    for s in SimCore::new(&short_scenario(3.0)).map(|(io, _)| io) {
        core.handle_sample(&s).unwrap();
    }
    let text = serde_json::to_string(&core.checkpoint()).unwrap();
    let back = ServiceCheckpoint::from_json(&text).unwrap();
    assert_eq!(back.config.adapt_between_s, Some([0.0, f64::INFINITY]));
    let mut resumed = AdapterCore::new(&model(), open).unwrap();
    resumed.restore(&back).unwrap();
    assert_eq!(resumed.checkpoint(), core.checkpoint());
}

#[test]
fn a_plant_restarting_with_a_new_run_id_is_followed_not_refused() {
    let run = |id: u64, seconds: f64| -> Vec<IoSample> {
        SimCore::new(&short_scenario(seconds)).with_run(id).map(|(io, _)| io).collect()
    };
    let mut core = AdapterCore::new(&model(), config()).unwrap();
    let first = run(1, 5.0);
    for s in &first {
        core.handle_sample(s).unwrap();
    }
    // The same run going back is refused; a new run from seq 0 is a restart.
    assert_eq!(core.handle_sample(&first[3]).unwrap_err().reason, RejectReason::OutOfOrder);
    let updates: Vec<_> = run(2, 5.0).iter().filter_map(|s| core.handle_sample(s).unwrap()).collect();
    let c = core.counters();
    assert_eq!((c.restarts, c.gaps, c.used), (1, 1, 100));
    // After the restart, the warm-up again, then the windows: as many as on the first run.
    let mut fresh = AdapterCore::new(&model(), config()).unwrap();
    let want = first.iter().filter_map(|s| fresh.handle_sample(s).unwrap()).count();
    assert_eq!(updates.len(), want);
    // A new run that continues seq (a simulator started with --start) is the same stream.
    let before = core.counters();
    let next = IoSample { seq: 50, run: Some(3), ..run(2, 5.1)[50].clone() };
    core.handle_sample(&next).unwrap();
    assert_eq!((core.counters().restarts, core.counters().gaps), (before.restarts, before.gaps));
}

#[test]
fn a_restored_core_continues_exactly() {
    let file = model();
    let samples: Vec<_> = SimCore::new(&short_scenario(25.0)).map(|(io, _)| io).collect();
    let (head, tail) = samples.split_at(137);
    let mut whole = AdapterCore::new(&file, config()).unwrap();
    for s in head {
        whole.handle_sample(s).unwrap();
    }
    let text = serde_json::to_string(&whole.checkpoint()).unwrap();
    let checkpoint = ServiceCheckpoint::from_json(&text).unwrap();
    assert_eq!(checkpoint, whole.checkpoint());
    let mut resumed = AdapterCore::new(&file, config()).unwrap();
    resumed.restore(&checkpoint).unwrap();
    assert_eq!(resumed.latest(), whole.latest());
    for s in tail {
        assert_eq!(
            whole.handle_sample(s).unwrap(),
            resumed.handle_sample(s).unwrap().map(|mut w| {
                // Only the wall-clock solve time may differ.
                w.solve_ms = whole.latest().solve_ms;
                w
            })
        );
    }
    assert!(resumed.version() > checkpoint.latest.version);
    assert_eq!(resumed.counters().used, 250);

    let mut other = AdapterCore::new(&file, AdapterConfig { mu: 0.5, ..config() }).unwrap();
    let refused = other.restore(&checkpoint).unwrap_err();
    assert!(matches!(&refused, CoreError::Checkpoint(why) if why.contains("(differing: mu;")), "{refused}");
    let gated = AdapterConfig {
        probation: None,
        gate: Some(crate::adaptation::GateSettings::recent(10)),
        ..config()
    };
    let refused = AdapterCore::new(&file, gated).unwrap().restore(&checkpoint).unwrap_err();
    assert!(refused.to_string().contains("(differing: gate, probation;"), "{refused}");
    let gru = ModelFile::from_json(include_str!("../../models/gru.json")).unwrap();
    let mut other = AdapterCore::new(&gru, config()).unwrap();
    assert!(matches!(other.restore(&checkpoint), Err(CoreError::Checkpoint(_))));
    let mut tampered = checkpoint.clone();
    tampered.latest.version += 1;
    assert!(AdapterCore::new(&file, config()).unwrap().restore(&tampered).is_err());
}

#[test]
fn a_gap_resets_the_window_and_is_counted() {
    let file = model();
    let samples: Vec<_> = SimCore::new(&short_scenario(20.0)).map(|(io, _)| io).collect();
    let mut core = AdapterCore::new(&file, config()).unwrap();
    let mut versions = Vec::new();
    for s in samples.iter().take(60).chain(samples.iter().skip(70)) {
        if let Some(w) = core.handle_sample(s).unwrap() {
            versions.push((w.version, w.seq_end));
        }
    }
    assert_eq!(core.counters().gaps, 1);
    // No window spans the gap: the first one after it ends a warm-up and a horizon later.
    let after: Vec<u64> = versions.iter().map(|&(_, end)| end).filter(|&end| end >= 60).collect();
    assert_eq!(after.first(), Some(&(70 + 20 + 9)));
    assert!(versions.windows(2).all(|w| w[1].0 == w[0].0 + 1));
}

#[test]
fn configs_are_checked() {
    let c = AdapterServiceConfig::from_toml("plant = \"p1\"\n[adapter]\nhorizon = 5\n").unwrap();
    assert_eq!(c.adapter.horizon, 5);
    assert!(c.validate().is_ok());
    assert!(AdapterServiceConfig::from_toml("plnt = 1").is_err());
    let bad = AdapterServiceConfig { plant: "a/b".into(), ..AdapterServiceConfig::default() };
    assert!(bad.validate().is_err());
    let bad = AdapterServiceConfig::from_toml("[adapter]\nhorizon = 0\n").unwrap();
    assert!(bad.validate().is_err());
    let huber = "[adapter.loss]\nkind = \"huber\"\nthreshold = 0.1\n";
    let c = AdapterServiceConfig::from_toml(huber).unwrap();
    assert_eq!(c.adapter.loss, crate::adaptation::WindowLoss::huber(0.1));
    let bad = AdapterServiceConfig::from_toml(&huber.replace("0.1", "-1")).unwrap();
    assert!(bad.validate().unwrap_err().to_string().contains("Huber threshold"));
    let s = SimConfig::from_toml("speed = 0\nwait_for = [\"adapter\"]\n").unwrap().validate().unwrap();
    assert_eq!(s.speed, 0.0);
    assert!(SimConfig::from_toml("wait_for = [\"nobody\"]\n").unwrap().validate().is_err());
    assert!(SimConfig::from_toml("speed = -1\n").unwrap().validate().is_err());
}

#[test]
fn a_settings_file_that_leaves_a_table_out_keeps_the_default_and_false_turns_it_off() {
    let one_number = AdapterServiceConfig::from_toml("[adapter]\nmu = 1\n").unwrap().adapter;
    let default = AdapterConfig::default();
    assert_eq!(one_number, AdapterConfig { mu: 1.0, ..default.clone() });
    assert!(one_number.probation.is_some() && one_number.noise_following.is_some());
    let off = "[adapter]\nprobation = false\nnoise_following = false\n";
    let off = AdapterServiceConfig::from_toml(off).unwrap().adapter;
    assert_eq!(off, AdapterConfig { probation: None, noise_following: None, ..default });
    let own =
        AdapterServiceConfig::from_toml("[adapter.probation]\nwindows = 4\nevery = 2\nsignificance = 1\n");
    assert_eq!(own.unwrap().adapter.probation.map(|p| (p.windows, p.every)), Some((4, 2)));
    // A gate needs probation turned off by name; a gate table alone is refused, saying so.
    let gated = "[adapter]\nprobation = false\n[adapter.gate]\nwindows = 4\n";
    assert_eq!(AdapterServiceConfig::from_toml(gated).unwrap().adapter.gate.map(|g| g.windows), Some(4));
    let both = AdapterServiceConfig::from_toml("[adapter.gate]\nwindows = 4\n").unwrap();
    assert!(both.validate().unwrap_err().to_string().contains("probation = false"));
    // The default of before probation, as docs/services.md tells a daemon to resume with it.
    let gate_default = "[adapter]\nmu = 30\nprobation = false\n[adapter.gate]\nwindows = 10\n";
    let gate_default = AdapterServiceConfig::from_toml(gate_default).unwrap().adapter;
    let gate = Some(crate::adaptation::GateSettings::recent(10));
    assert_eq!(gate_default, AdapterConfig { mu: 30.0, gate, probation: None, ..AdapterConfig::default() });
    let vague = AdapterServiceConfig::from_toml("[adapter]\ngate = true\n").unwrap_err();
    assert!(format!("{vague:#}").contains("false to turn it off"), "{vague:#}");
    // The paper's setting, both off, survives a round trip through TOML and JSON.
    let paper = AdapterConfig::paper();
    assert_eq!(toml::from_str::<AdapterConfig>(&toml::to_string(&paper).unwrap()).unwrap(), paper);
    assert_eq!(
        serde_json::from_str::<AdapterConfig>(&serde_json::to_string(&paper).unwrap()).unwrap(),
        paper
    );
}

#[test]
fn a_checkpoint_of_the_earlier_form_reads_as_written_and_restores() {
    // Checkpoints written before the switched tables were always written left them out when off,
    // and carried a curvature of n zeros whatever the prior.
    let paper = AdapterConfig { warmup: 20, ..AdapterConfig::paper() };
    let mut core = AdapterCore::new(&model(), paper.clone()).unwrap();
    for s in SimCore::new(&short_scenario(4.0)).map(|(io, _)| io) {
        core.handle_sample(&s).unwrap();
    }
    let mut old: serde_json::Value = serde_json::to_value(core.checkpoint()).unwrap();
    let config = old["config"].as_object_mut().unwrap();
    assert_eq!(config.remove("gate"), Some(serde_json::Value::Bool(false)));
    assert_eq!(config.remove("noise_following"), Some(serde_json::Value::Bool(false)));
    assert_eq!(config.remove("probation"), Some(serde_json::Value::Bool(false)));
    let back = ServiceCheckpoint::from_json(&old.to_string()).unwrap();
    assert_eq!(back, core.checkpoint());
    assert!(back.adapter.curvature.is_empty());
    let mut zeros = back.clone();
    zeros.adapter.curvature = vec![0.0; crate::models::RecurrentModel::n_params(&model().model)];
    let mut resumed = AdapterCore::new(&model(), paper).unwrap();
    resumed.restore(&zeros).unwrap();
    assert_eq!(resumed.checkpoint(), core.checkpoint());
    let mut wrong = back;
    wrong.adapter.curvature = vec![0.0; 3];
    assert!(resumed.restore(&wrong).is_err());
}

#[test]
fn a_checkpoint_of_the_previous_defaults_resumes_under_their_settings_files_only() {
    // The defaults of 2026-12-17 and 2026-12-18, written out: a checkpoint each wrote is
    // refused by today's default, which names probation as what differs, and resumes under
    // its own file.
    for file in [
        include_str!("../../scenarios/settings/probation-reactor2.toml"),
        include_str!("../../scenarios/settings/probation-zone-hysteresis.toml"),
    ] {
        let previous = AdapterConfig { warmup: 20, ..toml::from_str(file).unwrap() };
        let mut core = AdapterCore::new(&model(), previous.clone()).unwrap();
        for s in SimCore::new(&short_scenario(4.0)).map(|(io, _)| io) {
            core.handle_sample(&s).unwrap();
        }
        let text = serde_json::to_string(&core.checkpoint()).unwrap();
        let checkpoint = ServiceCheckpoint::from_json(&text).unwrap();
        let today = AdapterConfig { warmup: 20, ..AdapterConfig::default() };
        let refused = AdapterCore::new(&model(), today).unwrap().restore(&checkpoint).unwrap_err();
        assert!(refused.to_string().contains("(differing: probation;"), "{refused}");
        let mut resumed = AdapterCore::new(&model(), previous).unwrap();
        resumed.restore(&checkpoint).unwrap();
        assert_eq!(resumed.checkpoint(), core.checkpoint());
    }
}

#[test]
fn log_limiter_lets_one_line_per_kind_per_interval() {
    let mut l = LogLimiter::new(1000);
    assert_eq!(l.allow(&"a", 0), Some(0));
    assert_eq!(l.allow(&"a", 10), None);
    assert_eq!(l.allow(&"b", 10), Some(0));
    assert_eq!(l.allow(&"a", 500), None);
    assert_eq!(l.allow(&"a", 1000), Some(2));
    assert_eq!(l.allow(&"a", 1001), None);
}

#[test]
fn an_offline_run_reproduces_a_recording_and_spots_a_changed_bit() {
    use crate::recording::{Recording, RecordingWriter};
    use crate::topics::{io_key, weights_key, PlantId};
    let file = model();
    let plant = PlantId::default();
    let mut core = AdapterCore::new(&file, config()).unwrap();
    let mut w = RecordingWriter::new(std::io::Cursor::new(Vec::new()), &Default::default()).unwrap();
    for (io, _) in SimCore::new(&short_scenario(8.0)) {
        let payload = encode(&io).unwrap();
        w.write(&io_key(&plant), io.seq, io.seq, &payload).unwrap();
        if io.seq == 40 {
            w.write(&io_key(&plant), io.seq, io.seq, b"{\"seq\":").unwrap();
        }
        if let Some(mut update) = core.handle_payload(&payload).unwrap() {
            if update.version == 3 {
                update.theta[7] = f64::from_bits(update.theta[7].to_bits() ^ 1);
            }
            w.write(&weights_key(&plant), io.seq, io.seq, &encode(&update).unwrap()).unwrap();
        }
    }
    let recording = Recording::from_bytes(&w.finish().unwrap().into_inner()).unwrap();
    let report = adapt_recording(&recording, &file, config(), &plant).unwrap();
    // 80 samples after a 20-sample warm-up: windows end at 29, 39, …, 79.
    assert_eq!((report.io_messages, report.rejected.malformed), (81, 1));
    assert_eq!((report.recorded, report.matched, report.produced.len()), (6, 5, 6));
    assert_eq!(report.mismatches.len(), 1);
    assert_eq!(report.mismatches[0].0, 3);
    assert!(report.mismatches[0].1.contains("theta[7]"), "{}", report.mismatches[0].1);
    assert!(!report.reproduced());
    let other = AdapterConfig { mu: 0.2, ..config() };
    assert_eq!(adapt_recording(&recording, &file, other, &plant).unwrap().matched, 0);
}

#[test]
fn the_wire_termination_reads_as_the_solvers() {
    use crate::adaptation::TerminationReason as R;
    let every = [
        R::CostConverged,
        R::StepConverged,
        R::GradientConverged,
        R::MaxIterations,
        R::Timeout,
        R::NoProgress,
        R::ClosedForm,
    ];
    for reason in every {
        let wire = serde_json::to_string(&wire_termination(reason)).unwrap();
        assert_eq!(wire, serde_json::to_string(&reason).unwrap());
    }
}
