//! Vector-Jacobian product of one NNARX step, for backpropagation through time.
//!
//! Θ enters the step only through `g(x)`, which is both the output `ŷ_k` and
//! the newest entry of `x_{k+1}`. Their adjoints are summed first, so a single
//! backward pass through the feed-forward network serves both; the shift
//! register itself only moves adjoints one slot back.

use super::equations::{Adjoints, StepAdjoint, StepData};
use super::linalg::{axpy, gemv_t_acc, ger_acc};
use super::nnarx::Nnarx;
use super::traits::RecurrentModel;

impl StepAdjoint for Nnarx {
    fn scratch_len(&self) -> usize {
        2 * self.max_width()
    }

    fn backward_step(&self, step: StepData<'_>, adj: Adjoints<'_>, grad: &mut [f64], scratch: &mut [f64]) {
        let Adjoints { lam_next, dy, mut lam } = adj;
        let (nu, ny, nx) = (self.n_inputs(), self.n_outputs(), self.n_states());
        let lag = nx / (nu + ny);
        let yb = lag * ny;
        let theta = self.params();
        let x = &step.x[..nx];
        let acts = step.cache;
        if let Some(lam) = lam.as_deref_mut() {
            lam.fill(0.0);
            if let Some(ln) = lam_next {
                axpy(1.0, &ln[ny..yb], &mut lam[..yb - ny]);
                axpy(1.0, &ln[yb + nu..nx], &mut lam[yb..nx - nu]);
            }
        }
        if lam_next.is_none() && dy.is_none() {
            return;
        }
        let maxw = self.max_width();
        let (buf_a, buf_b) = scratch[..2 * maxw].split_at_mut(maxw);
        let (mut cur, mut other) = (buf_a, buf_b);
        let delta = &mut cur[..ny];
        delta.fill(0.0);
        if let Some(dy) = dy {
            axpy(1.0, dy, delta);
        }
        if let Some(ln) = lam_next {
            axpy(1.0, &ln[..ny], delta);
        }

        let layers = self.layers();
        let (hidden, out) = layers.split_at(layers.len() - 1);
        let mut off = self.hidden_total();
        // `cur[..rows]` holds the adjoint of the current layer's
        // pre-activation; walk from the output layer back to the state.
        let mut layer = out[0];
        let mut l = hidden.len();
        loop {
            let input: &[f64] = if l == 0 { x } else { &acts[off - layer.cols..off] };
            let delta = &cur[..layer.rows];
            ger_acc(&mut grad[layer.w..layer.b], delta, input);
            axpy(1.0, delta, &mut grad[layer.b..layer.b + layer.rows]);
            if l == 0 {
                if let Some(lam) = lam.as_deref_mut() {
                    gemv_t_acc(&theta[layer.w..layer.b], delta, &mut lam[..nx]);
                }
                return;
            }
            let next = &mut other[..layer.cols];
            next.fill(0.0);
            gemv_t_acc(&theta[layer.w..layer.b], delta, next);
            off -= layer.cols;
            for (d, a) in next.iter_mut().zip(&acts[off..off + layer.cols]) {
                *d *= 1.0 - a * a;
            }
            std::mem::swap(&mut cur, &mut other);
            l -= 1;
            layer = hidden[l];
        }
    }
}
