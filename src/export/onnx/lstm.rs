//! The LSTM's step as operators: `x = [c, h]`, the four gates from one product each of `u` and
//! `h` by the stacked gate weights, then `c⁺ = f∘c + i∘tanh(·)`, `h⁺ = o∘tanh(c⁺)` and the
//! readout `y = U_y h + b_y` from the state before the step.

use super::graph::Graph;
use super::Step;
use crate::models::{
    GatedLayout, Lstm, RecurrentModel, LSTM_CANDIDATE, LSTM_FORGET, LSTM_INPUT, LSTM_OUTPUT,
};

/// Writes the step of `model` on the state `x` and the normalised input `u`.
pub(super) fn step(g: &mut Graph, model: &Lstm, x: &str, u: &str) -> Step {
    let (nu, nh, ny) = (model.n_inputs(), model.hidden(), model.n_outputs());
    let theta = model.params();
    // The sigmoid gates first, then the candidate: one slice takes all three sigmoids.
    let gates = [LSTM_FORGET, LSTM_INPUT, LSTM_OUTPUT, LSTM_CANDIDATE];
    let w = g.stacked_transposed("lstm_w", theta, &gates.map(|k| model.w(k)), nh, nu);
    let r = g.stacked_transposed("lstm_u", theta, &gates.map(|k| model.u(k)), nh, nh);
    let b = g.stacked("lstm_b", theta, &gates.map(|k| model.b(k)), nh);
    let c = g.columns(x, 0, nh);
    let h = g.columns(x, nh, 2 * nh);
    // b + W u + U h, summed in the order the library sums it.
    let wu = g.matmul(u, &w);
    let with_bias = g.add(&wu, &b);
    let uh = g.matmul(&h, &r);
    let pre = g.add(&with_bias, &uh);
    let sig_pre = g.columns(&pre, 0, 3 * nh);
    let sig = g.sigmoid(&sig_pre);
    let forget = g.columns(&sig, 0, nh);
    let input = g.columns(&sig, nh, 2 * nh);
    let output = g.columns(&sig, 2 * nh, 3 * nh);
    let cand_pre = g.columns(&pre, 3 * nh, 4 * nh);
    let candidate = g.tanh(&cand_pre);
    let kept = g.mul(&forget, &c);
    let written = g.mul(&input, &candidate);
    let c_next = g.add(&kept, &written);
    let tc = g.tanh(&c_next);
    let h_next = g.mul(&output, &tc);
    let x_next = g.concat(&[&c_next, &h_next]);
    let y = g.affine("lstm_readout", &h, theta, (model.uy(), model.by()), ny, nh);
    Step { x_next, y }
}
