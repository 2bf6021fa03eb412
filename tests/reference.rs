//! The plant against vectors from an independent integrator (SciPy DOP853, rtol 1e-11,
//! atol 1e-12; see tests/reference/README.md): max relative error 1e-6 on every output at every
//! sample, for the nominal and the drifting plant.

use lifelong::data::parse_sequence;
use lifelong::plant::{simulate, DriftSchedule, Plant, OUTPUT_NAMES};

fn max_relative_error(file: &str, plant: &Plant) -> f64 {
    let path = format!("{}/tests/reference/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("reference vector present");
    let reference = parse_sequence(&text).expect("reference vector parses");
    let simulated = simulate(plant, &reference.outputs[0], &reference.inputs);
    let mut worst = (0.0, 0, 0);
    for (k, (s, r)) in simulated.iter().zip(&reference.outputs).enumerate() {
        for i in 0..4 {
            let e = (s[i] - r[i]).abs() / r[i].abs();
            if e > worst.0 {
                worst = (e, k, i);
            }
        }
    }
    println!("{file}: max relative error {:.3e} at sample {} on {}", worst.0, worst.1, OUTPUT_NAMES[worst.2]);
    worst.0
}

#[test]
fn nominal_plant_matches_the_reference_vector() {
    assert!(max_relative_error("plant_nominal_seed7.csv", &Plant::nominal()) < 1e-6);
}

#[test]
fn drifting_plant_matches_the_reference_vector() {
    let plant = Plant::with_drift(DriftSchedule::paper());
    assert!(max_relative_error("plant_drift_seed7.csv", &plant) < 1e-6);
}
