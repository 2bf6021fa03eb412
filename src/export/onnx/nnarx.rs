//! The NNARX's step as operators: the tanh layers and the linear output layer on the lag
//! state, then the shift of the lag window, `x⁺ = [ŷ, y_{k-1} … y_{k-lag+1}, u, u_{k-1} …
//! u_{k-lag+1}]`, as slices of `x` concatenated with the new output and input.

use super::graph::Graph;
use super::Step;
use crate::models::{Nnarx, RecurrentModel};

/// Writes the step of `model` on the state `x` and the normalised input `u`.
pub(super) fn step(g: &mut Graph, model: &Nnarx, x: &str, u: &str) -> Step {
    let (nu, ny, lag) = (model.n_inputs(), model.n_outputs(), model.config().lag);
    let theta = model.params();
    let layers = model.layers();
    let (hidden, out) = layers.split_at(layers.len() - 1);
    let mut a = x.to_string();
    for (l, layer) in hidden.iter().enumerate() {
        let pre = g.affine(&format!("nnarx_layer{l}"), &a, theta, (layer.w, layer.b), layer.rows, layer.cols);
        a = g.tanh(&pre);
    }
    let last = &out[0];
    let y = g.affine("nnarx_output", &a, theta, (last.w, last.b), last.rows, last.cols);
    // With lag 1 the older samples are none: no empty slice is written.
    let yb = lag * ny;
    let older_y = (lag > 1).then(|| g.columns(x, 0, yb - ny));
    let older_u = (lag > 1).then(|| g.columns(x, yb, yb + (lag - 1) * nu));
    let mut parts: Vec<&str> = vec![&y];
    parts.extend(older_y.as_deref());
    parts.push(u);
    parts.extend(older_u.as_deref());
    let x_next = g.concat(&parts);
    Step { x_next, y }
}
