//! The simulator's core in closed loop: a closed-loop scenario's plant run, one sample at a
//! time, taking its manipulated inputs from the controller's commands and the others from the
//! scenario's disturbance schedule. The same plant, noise (the scenario's seed, stream 1) and
//! schedules as `lifelong control`'s in-process loop.
//!
//! The exchange, per sample k: the core gives io sample k (u_k as applied, y_k), then steps the
//! plant with u_k; a command answering sample k sets the manipulated inputs of sample k + 1.
//! If none has come when sample k + 1 is taken, the last command is held and the sample is
//! counted missing; a command that comes later (or again) is counted late and dropped. So the
//! plant never waits for its controller longer than its caller decides.

use std::collections::{BTreeMap, BTreeSet};

use crate::experiment::closed_loop::ControlScenario;
use crate::messages::{
    decode, CommandRefusals, IoSample, LoopMetrics, PlantCommand, RejectReason, Truth, PROTOCOL_VERSION,
};
use crate::plant::{NamedParameters, SimulatedPlant};
use crate::rng::Rng;

/// Why a command was not applied.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CommandRefused {
    /// The counter it went to: malformed, dimension, non_finite, other_run or late.
    pub reason: &'static str,
    /// What was wrong, for the log.
    pub detail: String,
}

/// What became of the commands.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopCounters {
    /// io samples given.
    pub published: u64,
    /// Commands offered.
    pub received: u64,
    /// Commands applied.
    pub applied: u64,
    /// Commands after their sample's deadline, or for a sample already answered.
    pub late: u64,
    /// Samples taken with the last command held, none having answered the sample before.
    pub missing: u64,
    /// Commands refused.
    pub refused: CommandRefusals,
}

/// See the module documentation.
#[derive(Debug, Clone)]
pub struct LoopSimCore {
    plant: SimulatedPlant,
    scenario: ControlScenario,
    state: Vec<f64>,
    k: usize,
    samples: usize,
    noise: Vec<f64>,
    noise_rng: Rng,
    /// Name and input index of each manipulated input.
    manipulated: Vec<(String, usize)>,
    /// The manipulated inputs of the next sample, plant units.
    next: Vec<f64>,
    /// Whether a command has answered the last sample given.
    answered: bool,
    reported: Vec<String>,
    run: Option<u64>,
    counters: LoopCounters,
}

impl LoopSimCore {
    /// The run of `scenario`'s plant over its `duration_s`, starting from its initial inputs.
    pub fn new(scenario: &ControlScenario) -> Self {
        let signals = scenario.plant.system.signals();
        let manipulated: Vec<(String, usize)> = scenario
            .control
            .manipulated
            .iter()
            .filter_map(|m| Some((m.name.clone(), signals.inputs.iter().position(|s| s.name == m.name)?)))
            .collect();
        let initial = scenario.initial_inputs();
        let next = manipulated.iter().map(|(_, i)| initial[*i]).collect();
        let mut reported: Vec<String> = scenario.plant.drift.iter().map(|c| c.parameter.clone()).collect();
        reported.sort();
        reported.dedup();
        if reported.is_empty() {
            reported.push(scenario.plant.system.benchmark_drift().drift[0].parameter.clone());
        }
        Self {
            plant: scenario.plant.plant(),
            state: scenario.plant.initial_state(),
            k: 0,
            samples: scenario.plant.samples(),
            noise: scenario.plant.noise_sigma(),
            noise_rng: Rng::for_stream(scenario.plant.seed, &[1]),
            scenario: scenario.clone(),
            manipulated,
            next,
            answered: true,
            reported,
            run: None,
            counters: LoopCounters::default(),
        }
    }

    /// Stamps every io sample with this run id; a command answering another run is refused.
    pub fn with_run(mut self, run: u64) -> Self {
        self.run = Some(run);
        self
    }

    /// Samples in the run.
    pub fn len(&self) -> usize {
        self.samples
    }

    /// True for a run of no samples.
    pub fn is_empty(&self) -> bool {
        self.samples == 0
    }

    /// Plant time of the next sample; `None` at the run's end.
    pub fn next_time(&self) -> Option<f64> {
        (self.k < self.samples).then(|| self.plant.sample_time(self.k))
    }

    /// Whether a command has answered the last sample given (true before the first).
    pub fn answered(&self) -> bool {
        self.answered
    }

    /// The counters.
    pub fn counters(&self) -> LoopCounters {
        self.counters
    }

    /// The next sample, its inputs those in force (the last command's manipulated inputs, the
    /// schedule's others), and the plant stepped; `None` at the run's end.
    pub fn next_sample(&mut self) -> Option<(IoSample, Truth)> {
        if self.k >= self.samples {
            return None;
        }
        if !self.answered {
            self.counters.missing += 1;
        }
        let t = self.plant.sample_time(self.k);
        let mut u = self.scenario.inputs_at(t);
        for ((_, i), v) in self.manipulated.iter().zip(&self.next) {
            u[*i] = *v;
        }
        let y: Vec<f64> = self
            .plant
            .output(&self.state)
            .iter()
            .zip(&self.noise)
            .map(|(v, s)| v + s * self.noise_rng.normal())
            .collect();
        let parameters = self.plant.parameters_at(t);
        let params: BTreeMap<String, f64> =
            self.reported.iter().map(|p| (p.clone(), parameters.get_named(p).unwrap_or(f64::NAN))).collect();
        let seq = self.k as u64;
        self.state = self.plant.step(&self.state, &u, t);
        self.k += 1;
        self.answered = false;
        self.counters.published += 1;
        Some((IoSample { seq, t, u, y, run: self.run }, Truth { seq, t, params }))
    }

    fn refuse(&mut self, reason: &'static str, detail: String) -> CommandRefused {
        let r = &mut self.counters.refused;
        match reason {
            "malformed" => r.malformed += 1,
            "dimension" => r.dimension += 1,
            "non_finite" => r.non_finite += 1,
            "other_run" => r.other_run += 1,
            _ => self.counters.late += 1,
        }
        CommandRefused { reason, detail }
    }

    /// A command payload: applied from the next sample on if it answers the last sample
    /// given, in time; otherwise refused and counted.
    ///
    /// # Errors
    /// [`CommandRefused`]: not a command, not exactly the manipulated inputs, a non-finite
    /// value, another run's or a future sample's (other_run), or late.
    pub fn command(&mut self, payload: &[u8]) -> Result<(), CommandRefused> {
        self.counters.received += 1;
        let c = match decode::<PlantCommand>(payload) {
            Ok(c) => c,
            Err(e) => {
                let reason = match e.reason() {
                    RejectReason::NonFinite => "non_finite",
                    RejectReason::Dimension => "dimension",
                    _ => "malformed",
                };
                return Err(self.refuse(reason, e.to_string()));
            }
        };
        let names: BTreeSet<&str> = c.inputs.keys().map(String::as_str).collect();
        let wanted: BTreeSet<&str> = self.manipulated.iter().map(|(n, _)| n.as_str()).collect();
        if names != wanted {
            return Err(self.refuse("dimension", format!("seq {}: inputs {names:?}, not {wanted:?}", c.seq)));
        }
        if self.run.is_some() && c.run != self.run {
            return Err(self.refuse("other_run", format!("seq {}: run {:?}", c.seq, c.run)));
        }
        let last = self.k.checked_sub(1).map(|k| k as u64);
        match last {
            Some(last) if c.seq == last && !self.answered => {}
            Some(last) if c.seq > last => {
                return Err(self.refuse("other_run", format!("seq {}: not published yet", c.seq)))
            }
            None => return Err(self.refuse("other_run", format!("seq {}: nothing published yet", c.seq))),
            _ => return Err(self.refuse("late", format!("seq {}", c.seq))),
        }
        self.next = self.manipulated.iter().map(|(n, _)| c.inputs[n]).collect();
        self.answered = true;
        self.counters.applied += 1;
        Ok(())
    }

    /// The loop's record; `uptime_s` is the service's.
    pub fn metrics(&self, uptime_s: f64) -> LoopMetrics {
        let c = &self.counters;
        LoopMetrics {
            protocol_version: PROTOCOL_VERSION,
            uptime_s: if uptime_s.is_finite() { uptime_s } else { 0.0 },
            samples_published: c.published,
            commands_received: c.received,
            commands_applied: c.applied,
            commands_late: c.late,
            commands_missing: c.missing,
            commands_refused: c.refused,
            last_seq: self.k.checked_sub(1).map(|k| k as u64),
        }
    }
}
