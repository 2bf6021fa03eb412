//! Vector-Jacobian product of one LSTM step, for backpropagation through time.
//!
//! Each gate row `i` of `W_g`, `U_g`, `b_g` only drives unit `i`, so the
//! Θ-gradient of a step is a rank-one update per gate,
//! `δa_g ⊗ [u; h; 1]`, computed in place in the flat gradient without any
//! per-step Jacobian matrix.

use super::backprop::{StepAdjoint, StepData};
use super::gated::GatedLayout;
use super::linalg::{axpy, gemv_t_acc, ger_acc};
use super::lstm::{Lstm, C, F, I, O};
use super::traits::RecurrentModel;

impl StepAdjoint for Lstm {
    fn cache_len(&self) -> usize {
        5 * self.hidden()
    }

    fn scratch_len(&self) -> usize {
        4 * self.hidden()
    }

    fn forward_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], y: &mut [f64], cache: &mut [f64]) {
        self.readout(x, y);
        self.forward(x, u, x_next, cache);
    }

    fn backward_step(
        &self,
        step: StepData<'_>,
        lam_next: Option<&[f64]>,
        dy: Option<&[f64]>,
        mut lam: Option<&mut [f64]>,
        grad: &mut [f64],
        scratch: &mut [f64],
    ) {
        let (nu, nh) = (self.n_inputs(), self.hidden());
        let theta = self.params();
        let (c, h) = step.x.split_at(nh);
        if let Some(lam) = lam.as_deref_mut() {
            lam.fill(0.0);
        }
        if let Some(lam_next) = lam_next {
            let (lc_next, lh_next) = lam_next.split_at(nh);
            let cache = step.cache;
            let da = &mut scratch[..4 * nh];
            for i in 0..nh {
                let (f, ig, o) = (cache[i], cache[nh + i], cache[2 * nh + i]);
                let (ct, tc) = (cache[3 * nh + i], cache[4 * nh + i]);
                let dcn = lc_next[i] + lh_next[i] * o * (1.0 - tc * tc);
                da[O * nh + i] = lh_next[i] * tc * o * (1.0 - o);
                da[F * nh + i] = dcn * c[i] * f * (1.0 - f);
                da[I * nh + i] = dcn * ct * ig * (1.0 - ig);
                da[C * nh + i] = dcn * ig * (1.0 - ct * ct);
                if let Some(lam) = lam.as_deref_mut() {
                    lam[i] = dcn * f;
                }
            }
            for gate in [F, I, O, C] {
                let dag = &da[gate * nh..(gate + 1) * nh];
                let (w, r, b) = (self.w(gate), self.u(gate), self.b(gate));
                ger_acc(&mut grad[w..w + nh * nu], dag, step.u);
                ger_acc(&mut grad[r..r + nh * nh], dag, h);
                axpy(1.0, dag, &mut grad[b..b + nh]);
                if let Some(lam) = lam.as_deref_mut() {
                    gemv_t_acc(&theta[r..r + nh * nh], dag, &mut lam[nh..]);
                }
            }
        }
        if let Some(dy) = dy {
            let ny = self.n_outputs();
            let (uy, by) = (self.uy(), self.by());
            ger_acc(&mut grad[uy..uy + ny * nh], dy, h);
            axpy(1.0, dy, &mut grad[by..by + ny]);
            if let Some(lam) = lam {
                gemv_t_acc(&theta[uy..uy + ny * nh], dy, &mut lam[nh..]);
            }
        }
    }
}
