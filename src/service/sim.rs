//! The simulator's core: a scenario's plant run produced one sample at a time, with the same
//! numbers as [`crate::experiment::scenario_samples`] (the excitation drawn from the scenario's
//! seed, stream 0) plus the scenario's measurement noise (stream 1, as `lifelong simulate`).

use crate::data::add_measurement_noise;
use crate::messages::{IoSample, Truth};
use crate::plant::{NamedParameters, SimulatedPlant};
use crate::rng::Rng;
use crate::scenario::Scenario;
use std::collections::BTreeMap;

/// The run; an iterator of (io, truth) pairs, one per sampling period.
#[derive(Debug, Clone)]
pub struct SimCore {
    plant: SimulatedPlant,
    inputs: Vec<Vec<f64>>,
    state: Vec<f64>,
    k: usize,
    noise: Vec<f64>,
    noise_rng: Rng,
    reported: Vec<String>,
    run: Option<u64>,
}

impl SimCore {
    /// The run of `scenario` over its `duration_s`.
    pub fn new(scenario: &Scenario) -> Self {
        let mut rng = Rng::for_stream(scenario.seed, &[0]);
        let inputs = scenario.excitation().generate(&mut rng, scenario.samples());
        let mut reported: Vec<String> = scenario.drift.iter().map(|c| c.parameter.clone()).collect();
        reported.sort();
        reported.dedup();
        if reported.is_empty() {
            reported.push(scenario.system.benchmark_drift().drift[0].parameter.clone());
        }
        Self {
            plant: scenario.plant(),
            inputs,
            state: scenario.initial_state(),
            k: 0,
            noise: scenario.noise_sigma(),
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

    /// The parameters reported on the truth topic: those the drift changes (if none, the one
    /// the plant's benchmark drift changes: kA, k1).
    pub fn reported_parameters(&self) -> &[String] {
        &self.reported
    }
}

impl Iterator for SimCore {
    type Item = (IoSample, Truth);

    fn next(&mut self) -> Option<Self::Item> {
        let u = self.inputs.get(self.k)?.clone();
        let t = self.plant.sample_time(self.k);
        let mut y = [self.plant.output(&self.state)];
        if self.noise.iter().any(|&s| s > 0.0) {
            add_measurement_noise(&mut y, &self.noise, &mut self.noise_rng);
        }
        let [y] = y;
        let parameters = self.plant.parameters_at(t);
        let params: BTreeMap<String, f64> =
            self.reported.iter().map(|p| (p.clone(), parameters.get_named(p).unwrap_or(f64::NAN))).collect();
        let seq = self.k as u64;
        self.state = self.plant.step(&self.state, &u, t);
        self.k += 1;
        Some((IoSample { seq, t, u, y, run: self.run }, Truth { seq, t, params }))
    }
}
