//! The ESN's step as operators: the fixed reservoir is constants like any weight,
//! `x⁺ = (1 − α) x + α tanh(W_x x + W_u u + b)`, and the readout `y = W_out [x; 1]` from the
//! state before the step.

use super::graph::Graph;
use super::Step;
use crate::models::{Esn, RecurrentModel};

/// Writes the step of `model` on the state `x` and the normalised input `u`.
pub(super) fn step(g: &mut Graph, model: &Esn, x: &str, u: &str) -> Step {
    let (nu, n, ny) = (model.n_inputs(), model.config().units, model.n_outputs());
    let reservoir = model.reservoir();
    let alpha = model.config().leak_rate;
    let wx = g.transposed("esn_w_x", &reservoir.w_x, n, n);
    let wu = g.transposed("esn_w_u", &reservoir.w_u, n, nu);
    let bias = g.constant("esn_bias", &[n], &reservoir.bias);
    let xw = g.matmul(x, &wx);
    let with_bias = g.add(&xw, &bias);
    let uw = g.matmul(u, &wu);
    let pre = g.add(&with_bias, &uw);
    let a = g.tanh(&pre);
    let keep = g.scalar("esn_keep", 1.0 - alpha);
    let leak = g.scalar("esn_leak_rate", alpha);
    let kept = g.mul(x, &keep);
    let written = g.mul(&a, &leak);
    let x_next = g.add(&kept, &written);
    // W_out is `ny x (n + 1)`, its last column the bias.
    let theta = model.params();
    let (w_out, b_out): (Vec<f64>, Vec<f64>) = {
        let mut w = Vec::with_capacity(ny * n);
        let mut b = Vec::with_capacity(ny);
        for row in theta.chunks_exact(n + 1) {
            w.extend_from_slice(&row[..n]);
            b.push(row[n]);
        }
        (w, b)
    };
    let mut readout = w_out;
    readout.extend_from_slice(&b_out);
    let y = g.affine("esn_readout", x, &readout, (0, ny * n), ny, n);
    Step { x_next, y }
}
