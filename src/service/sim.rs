//! The simulator's core: a scenario's plant run produced one sample at a time, with the same
//! numbers as [`crate::experiment::scenario_samples`] (the excitation drawn from the scenario's
//! seed, stream 0) plus the scenario's measurement noise (stream 1, as `lifelong simulate`).

use crate::data::add_measurement_noise;
use crate::messages::{IoSample, Truth};
use crate::plant::{Input, ParameterName, Plant, State, N_OUTPUTS};
use crate::rng::Rng;
use crate::scenario::Scenario;
use std::collections::BTreeMap;

/// The run; an iterator of (io, truth) pairs, one per sampling period.
#[derive(Debug, Clone)]
pub struct SimCore {
    plant: Plant,
    inputs: Vec<Input>,
    state: State,
    k: usize,
    noise: [f64; N_OUTPUTS],
    noise_rng: Rng,
    reported: Vec<ParameterName>,
    run: Option<u64>,
}

impl SimCore {
    /// The run of `scenario` over its `duration_s`.
    pub fn new(scenario: &Scenario) -> Self {
        let mut rng = Rng::for_stream(scenario.seed, &[0]);
        let inputs = scenario.excitation.generate(&mut rng, scenario.samples());
        let mut reported: Vec<ParameterName> = scenario.drift.iter().map(|c| c.parameter).collect();
        reported.sort();
        reported.dedup();
        if reported.is_empty() {
            reported.push(ParameterName::KA);
        }
        Self {
            plant: scenario.plant(),
            inputs,
            state: scenario.initial_state,
            k: 0,
            noise: scenario.noise.as_array(),
            noise_rng: Rng::for_stream(scenario.seed, &[1]),
            reported,
            run: None,
        }
    }

    /// Stamps every io sample with this run id (see [`IoSample::run`]).
    pub fn with_run(mut self, run: u64) -> Self {
        self.run = Some(run);
        self
    }

    /// Samples in the run.
    pub fn len(&self) -> usize {
        self.inputs.len()
    }

    /// True for a run of no samples.
    pub fn is_empty(&self) -> bool {
        self.inputs.is_empty()
    }

    /// The parameters reported on the truth topic: those the drift changes (kA if none).
    pub fn reported_parameters(&self) -> &[ParameterName] {
        &self.reported
    }
}

impl Iterator for SimCore {
    type Item = (IoSample, Truth);

    fn next(&mut self) -> Option<Self::Item> {
        let u = *self.inputs.get(self.k)?;
        let t = Plant::sample_time(self.k);
        let mut y = [self.state];
        if self.noise.iter().any(|&s| s > 0.0) {
            add_measurement_noise(&mut y, &self.noise, &mut self.noise_rng);
        }
        let parameters = self.plant.parameters_at(t);
        let params: BTreeMap<ParameterName, f64> =
            self.reported.iter().map(|&p| (p, parameters.get(p))).collect();
        let seq = self.k as u64;
        self.state = self.plant.step(&self.state, &u, t);
        self.k += 1;
        Some((IoSample { seq, t, u, y: y[0], run: self.run }, Truth { seq, t, params }))
    }
}
