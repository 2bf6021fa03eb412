//! The Zenoh messages, decoded by [`decode`] as every service decodes a payload: the io sample
//! (the adapter, the controller), the weights (the controller, subscribers), the command (the
//! simulator in closed loop) and the model in force (the `model` query's answer). An accepted
//! message must hold what its type promises (finite values, non-empty and consistent
//! dimensions) and must encode again, since [`encode`] checks what a receiver checks.

use super::sim::{model_files, run};
use super::{all_finite, ensure, Target, Verdict};
use crate::mutate::Format;
use lifelong::messages::{
    decode, encode, IoSample, Message, ModelInForce, PlantCommand, Termination, Weights,
};
use lifelong::models::RecurrentModel;
use lifelong::plant::System;
use std::collections::BTreeMap;

/// A message decoder: its name, valid messages, and the invariants of an accepted one.
pub struct MessageTarget<M> {
    name: &'static str,
    corpus: Vec<M>,
    invariants: fn(&M) -> Result<(), String>,
}

impl<M: Message> Target for MessageTarget<M> {
    fn name(&self) -> &'static str {
        self.name
    }

    fn format(&self) -> Format {
        Format::Json
    }

    fn corpus(&self) -> Vec<Vec<u8>> {
        self.corpus.iter().map(|m| encode(m).expect("a corpus message encodes")).collect()
    }

    fn check(&self, input: &[u8]) -> Verdict {
        match decode::<M>(input) {
            Err(_) => Verdict::Refused,
            Ok(message) => Verdict::from_invariants((self.invariants)(&message).and_then(|()| {
                encode(&message).map(|_| ()).map_err(|e| format!("accepted but does not encode: {e}"))
            })),
        }
    }
}

fn time(t: f64) -> Result<(), String> {
    ensure(t.is_finite() && t >= 0.0, || format!("t = {t} accepted"))
}

/// io samples of both plants, with and without a run id.
pub fn io() -> MessageTarget<IoSample> {
    let mut corpus: Vec<IoSample> = System::ALL.iter().flat_map(|&s| run(s, 8)).map(|(io, _)| io).collect();
    for (i, sample) in corpus.iter_mut().enumerate().filter(|(i, _)| i % 3 == 0) {
        sample.run = Some(0x5eed + i as u64);
    }
    MessageTarget {
        name: "io",
        corpus,
        invariants: |s| {
            time(s.t)?;
            ensure(!s.u.is_empty() && !s.y.is_empty(), || "an empty u or y accepted".into())?;
            all_finite("u", &s.u)?;
            all_finite("y", &s.y)
        },
    }
}

/// Weights of each shipped model: version 0, an accepted update, one refused with a candidate.
pub fn weights() -> MessageTarget<Weights> {
    let mut corpus = Vec::new();
    for file in model_files() {
        let theta = file.model.params().to_vec();
        let first = Weights {
            version: 0,
            seq_end: 0,
            t: 0.0,
            model: file.model.family().name().into(),
            theta: theta.clone(),
            cost_before: None,
            cost_after: None,
            iterations: 0,
            termination: None,
            solve_ms: 0.0,
            accepted: true,
            guarded: false,
            candidate: None,
        };
        let update = Weights {
            version: 7,
            seq_end: 1040,
            t: 104.0,
            cost_before: Some(0.02),
            cost_after: Some(0.01),
            iterations: 4,
            termination: Some(Termination::CostConverged),
            solve_ms: 3.5,
            ..first.clone()
        };
        let gated = Weights {
            accepted: false,
            candidate: Some(theta.iter().map(|v| v * 1.01).collect()),
            termination: Some(Termination::MaxIterations),
            ..update.clone()
        };
        corpus.extend([first, update, gated]);
    }
    MessageTarget {
        name: "weights",
        corpus,
        invariants: |w| {
            time(w.t)?;
            ensure(["lstm", "gru", "nnarx", "esn"].contains(&w.model.as_str()), || {
                format!("unknown family {:?} accepted", w.model)
            })?;
            ensure(!w.theta.is_empty(), || "an empty theta accepted".into())?;
            all_finite("theta", &w.theta)?;
            if let Some(c) = &w.candidate {
                ensure(c.len() == w.theta.len(), || {
                    format!("a candidate of {} values for a theta of {} accepted", c.len(), w.theta.len())
                })?;
                all_finite("candidate", c)?;
            }
            ensure(w.solve_ms.is_finite() && w.solve_ms >= 0.0, || format!("solve_ms = {}", w.solve_ms))?;
            let costs = [w.cost_before, w.cost_after];
            ensure(costs.iter().flatten().all(|c| c.is_finite()), || "a non-finite cost kept".into())
        },
    }
}

/// Commands for each plant's manipulated inputs, as the controller publishes them.
pub fn command() -> MessageTarget<PlantCommand> {
    let mut corpus = Vec::new();
    for (k, (io, _)) in run(System::Reactor2, 4).into_iter().enumerate() {
        let inputs = BTreeMap::from([("F20".to_string(), io.u[4]), ("Q2".to_string(), io.u[5])]);
        let status = ["converged", "iteration_budget", "time_budget", "failed_solve"][k % 4];
        corpus.push(PlantCommand {
            seq: io.seq,
            t: io.t + 0.1,
            inputs,
            version: k as u64,
            solve_ms: 1.25,
            status: status.into(),
            run: (k % 2 == 0).then_some(77),
        });
    }
    MessageTarget {
        name: "command",
        corpus,
        invariants: |c| {
            time(c.t)?;
            ensure(!c.inputs.is_empty(), || "no input accepted".into())?;
            let values: Vec<f64> = c.inputs.values().copied().collect();
            all_finite("inputs", &values)?;
            ensure(c.solve_ms.is_finite() && c.solve_ms >= 0.0, || format!("solve_ms = {}", c.solve_ms))?;
            let status_ok =
                !c.status.is_empty() && c.status.chars().all(|ch| ch.is_ascii_lowercase() || ch == '_');
            ensure(status_ok, || format!("status {:?} accepted", c.status))
        },
    }
}

/// The model in force for each shipped model file.
pub fn model() -> MessageTarget<ModelInForce> {
    let corpus = model_files()
        .into_iter()
        .enumerate()
        .map(|(i, file)| ModelInForce { version: i as u64, seq_end: 10 * i as u64, t: i as f64, file })
        .collect();
    MessageTarget {
        name: "model",
        corpus,
        invariants: |m| {
            time(m.t)?;
            let (model, signals, n) = (&m.file.model, &m.file.signals, &m.file.normalisation);
            all_finite("theta", model.params())?;
            ensure(model.n_params() == model.params().len() && model.n_params() > 0, || {
                "theta's length".into()
            })?;
            ensure(
                model.n_inputs() == signals.n_inputs() && model.n_outputs() == signals.n_outputs(),
                || {
                    format!(
                        "a model of {}/{} for signals of {}/{}",
                        model.n_inputs(),
                        model.n_outputs(),
                        signals.n_inputs(),
                        signals.n_outputs()
                    )
                },
            )?;
            ensure(
                n.input_min.len() == signals.n_inputs() && n.output_max.len() == signals.n_outputs(),
                || "normalisation of the wrong length".into(),
            )?;
            let ranges = n.input_min.iter().zip(&n.input_max).chain(n.output_min.iter().zip(&n.output_max));
            for (lo, hi) in ranges {
                ensure(lo.is_finite() && hi.is_finite() && lo < hi, || {
                    format!("range [{lo}, {hi}] accepted")
                })?;
            }
            // The model in force takes a step of its own dimensions (the controller's first use).
            let mut next = vec![0.0; model.n_states()];
            model.step(&model.initial_state(), &vec![0.0; model.n_inputs()], &mut next);
            Ok(())
        },
    }
}
