//! The GRU's step as operators: the update and reset gates from one product each of `u` and
//! `x` by their stacked weights, the candidate from the reset state `f∘x`, then
//! `x⁺ = z∘x + (1 − z)∘r` and the readout `y = U_y x + b_y` from the state before the step.

use super::graph::Graph;
use super::Step;
use crate::models::{GatedLayout, Gru, RecurrentModel, GRU_CANDIDATE, GRU_RESET, GRU_UPDATE};

/// Writes the step of `model` on the state `x` and the normalised input `u`.
pub(super) fn step(g: &mut Graph, model: &Gru, x: &str, u: &str) -> Step {
    let (nu, nh, ny) = (model.n_inputs(), model.hidden(), model.n_outputs());
    let theta = model.params();
    let gates = [GRU_UPDATE, GRU_RESET];
    let w = g.stacked_transposed("gru_w", theta, &gates.map(|k| model.w(k)), nh, nu);
    let r = g.stacked_transposed("gru_u", theta, &gates.map(|k| model.u(k)), nh, nh);
    let b = g.stacked("gru_b", theta, &gates.map(|k| model.b(k)), nh);
    let wu = g.matmul(u, &w);
    let with_bias = g.add(&wu, &b);
    let ux = g.matmul(x, &r);
    let pre = g.add(&with_bias, &ux);
    let zf = g.sigmoid(&pre);
    let z = g.columns(&zf, 0, nh);
    let f = g.columns(&zf, nh, 2 * nh);
    let fx = g.mul(&f, x);
    let k = GRU_CANDIDATE;
    let wc = g.transposed("gru_candidate_w", &theta[model.w(k)..model.u(k)], nh, nu);
    let uc = g.transposed("gru_candidate_u", &theta[model.u(k)..model.b(k)], nh, nh);
    let bc = g.constant("gru_candidate_b", &[nh], &theta[model.b(k)..model.b(k) + nh]);
    let cw = g.matmul(u, &wc);
    let c_bias = g.add(&cw, &bc);
    let cu = g.matmul(&fx, &uc);
    let c_pre = g.add(&c_bias, &cu);
    let candidate = g.tanh(&c_pre);
    let one = g.scalar("one", 1.0);
    let kept = g.mul(&z, x);
    let share = g.sub(&one, &z);
    let written = g.mul(&share, &candidate);
    let x_next = g.add(&kept, &written);
    let y = g.affine("gru_readout", x, theta, (model.uy(), model.by()), ny, nh);
    Step { x_next, y }
}
