//! The samples a scenario's simulator publishes, made without a simulator: the adapter of an
//! experiment is fed exactly what it would see live.

use crate::adaptation::Sample;
use crate::data::add_measurement_noise;
use crate::rng::Rng;
use crate::scenario::Scenario;

/// The samples of a scenario's run, as its simulator publishes them: excitation drawn from its
/// seed (stream 0), outputs of its plant plus its measurement noise (stream 1).
pub fn scenario_samples(scenario: &Scenario) -> Vec<Sample> {
    let mut rng = Rng::for_stream(scenario.seed, &[0]);
    let inputs = scenario.excitation().generate(&mut rng, scenario.samples());
    let plant = scenario.plant();
    let mut outputs = plant.simulate(&scenario.initial_state(), &inputs);
    if !scenario.is_noise_free() {
        add_measurement_noise(
            &mut outputs,
            &scenario.noise_sigma(),
            &mut Rng::for_stream(scenario.seed, &[1]),
        );
    }
    inputs
        .into_iter()
        .zip(outputs)
        .enumerate()
        .map(|(k, (u, y))| Sample { seq: k as u64, t: plant.sample_time(k), u, y })
        .collect()
}
