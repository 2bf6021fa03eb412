//! The model file's normalisation as operators, so that the graph takes and gives physical
//! units: `u_n = 2 (u − u_min) / (u_max − u_min) − 1` in, `y = y_min + ½ (y_n + 1)
//! (y_max − y_min)` out, each in the order of operations the library uses.

use super::graph::Graph;
use crate::data::Normalisation;

/// The normalised input from the physical `u`.
pub(super) fn normalise_input(g: &mut Graph, n: &Normalisation, u: &str) -> String {
    let range: Vec<f64> = n.input_max.iter().zip(&n.input_min).map(|(hi, lo)| hi - lo).collect();
    let lo = g.constant("input_min", &[range.len()], &n.input_min);
    let range = g.constant("input_range", &[range.len()], &range);
    let two = g.scalar("two", 2.0);
    let one = g.scalar("one", 1.0);
    let shifted = g.sub(u, &lo);
    let doubled = g.mul(&two, &shifted);
    let unit = g.div(&doubled, &range);
    g.sub(&unit, &one)
}

/// The physical output from the normalised `y`.
pub(super) fn denormalise_output(g: &mut Graph, n: &Normalisation, y: &str) -> String {
    let range: Vec<f64> = n.output_max.iter().zip(&n.output_min).map(|(hi, lo)| hi - lo).collect();
    let lo = g.constant("output_min", &[range.len()], &n.output_min);
    let range = g.constant("output_range", &[range.len()], &range);
    let half = g.scalar("half", 0.5);
    let one = g.scalar("one", 1.0);
    let shifted = g.add(y, &one);
    let halved = g.mul(&half, &shifted);
    let scaled = g.mul(&halved, &range);
    g.add(&lo, &scaled)
}
