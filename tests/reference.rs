//! The simulated plants against vectors from independent integrators (SciPy DOP853; see
//! tests/reference/README.md and tests/reference/quadtank/README.md): max relative error 1e-6
//! on every output at every sample, for the nominal and the drifting plant of each.

use lifelong::data::parse_sequence;
use lifelong::plant::{DriftSchedule, System};

fn max_relative_error(file: &str, system: System, drift: DriftSchedule) -> f64 {
    let path = format!("{}/tests/reference/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("reference vector present");
    let signals = system.signals();
    let reference = parse_sequence(&text, &signals).expect("reference vector parses");
    let plant = system.plant(system.nominal(), drift).unwrap();
    // Reactor 2's outputs are its state; the quadruple tank starts at its P− levels.
    let x0 = match system {
        System::Reactor2 => reference.outputs[0].clone(),
        System::Quadtank => system.default_initial_state(),
    };
    let simulated = plant.simulate(&x0, &reference.inputs);
    let mut worst = (0.0, 0, 0);
    for (k, (s, r)) in simulated.iter().zip(&reference.outputs).enumerate() {
        for i in 0..signals.n_outputs() {
            let e = (s[i] - r[i]).abs() / r[i].abs();
            if e > worst.0 {
                worst = (e, k, i);
            }
        }
    }
    let name = signals.output_names()[worst.2];
    println!("{file}: max relative error {:.3e} at sample {} on {name}", worst.0, worst.1);
    worst.0
}

#[test]
fn nominal_reactor_matches_the_reference_vector() {
    assert!(max_relative_error("plant_nominal_seed7.csv", System::Reactor2, DriftSchedule::none()) < 1e-6);
}

#[test]
fn drifting_reactor_matches_the_reference_vector() {
    assert!(max_relative_error("plant_drift_seed7.csv", System::Reactor2, DriftSchedule::paper()) < 1e-6);
}

#[test]
fn nominal_quadruple_tank_matches_the_reference_vector() {
    let e = max_relative_error("quadtank/quadtank-nominal.csv", System::Quadtank, DriftSchedule::none());
    assert!(e < 1e-6);
}

#[test]
fn quadruple_tank_with_a_wearing_pump_matches_the_reference_vector() {
    let drift = System::Quadtank.benchmark_drift();
    assert!(max_relative_error("quadtank/quadtank-k1-drift.csv", System::Quadtank, drift) < 1e-6);
}

#[test]
fn quadruple_tank_next_to_an_empty_tank_matches_the_reference_vector() {
    // Tank 3 falls to 1e-4 cm, where the outflow's square root is not smooth.
    let e = max_relative_error("quadtank/quadtank-low-levels.csv", System::Quadtank, DriftSchedule::none());
    assert!(e < 1e-6);
}
