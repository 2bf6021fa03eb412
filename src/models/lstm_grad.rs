//! Vector-Jacobian product of one LSTM step, for backpropagation through time.
//!
//! Each gate row `i` of `W_g`, `U_g`, `b_g` only drives unit `i`, so the
//! Θ-gradient of a step is a rank-one update per gate,
//! `δa_g ⊗ [u; h; 1]`, computed in place in the flat gradient without any
//! per-step Jacobian matrix. Offline training and the moving-horizon solver
//! use the batched sweeps of `lstm_loss` and `lstm_window` instead of the
//! step-by-step ones.

use super::backprop::{Checked, Fit};
use super::equations::{Adjoints, StepAdjoint, StepData};
use super::gated::GatedLayout;
use super::linalg::gemv_t_acc;
use super::lstm::{cached_unit, Lstm, C, F, I, O};
use super::traits::{WindowJacobian, Workspace};

/// The backward step of unit `i` of the cell: from the adjoints `lc`, `lh` of
/// `c⁺_i`, `h⁺_i` and the cached activations, the adjoints of the four gate
/// pre-activations (indexed by gate) and of `c_i`.
pub(crate) fn unit_adjoint(cache: &[f64], nh: usize, i: usize, c: f64, lc: f64, lh: f64) -> ([f64; 4], f64) {
    let [f, ig, o, ct, tc] = cached_unit(cache, nh, i);
    let dcn = lc + lh * o * (1.0 - tc * tc);
    let mut da = [0.0; 4];
    da[O] = lh * tc * o * (1.0 - o);
    da[F] = dcn * c * f * (1.0 - f);
    da[I] = dcn * ct * ig * (1.0 - ig);
    da[C] = dcn * ig * (1.0 - ct * ct);
    (da, dcn * f)
}

impl StepAdjoint for Lstm {
    fn backward_step(&self, step: StepData<'_>, adj: Adjoints<'_>, grad: &mut [f64], scratch: &mut [f64]) {
        let Adjoints { lam_next, dy, mut lam } = adj;
        let nh = self.config.hidden;
        let theta = &self.base.theta;
        let (c, h) = step.x.split_at(nh);
        if let Some(lam) = lam.as_deref_mut() {
            lam.fill(0.0);
        }
        if let Some(lam_next) = lam_next {
            let (lc_next, lh_next) = lam_next.split_at(nh);
            let cache = step.cache;
            let da = &mut scratch[..4 * nh];
            for i in 0..nh {
                let (da_i, lam_c) = unit_adjoint(cache, nh, i, c[i], lc_next[i], lh_next[i]);
                for gate in [F, I, O, C] {
                    da[gate * nh + i] = da_i[gate];
                }
                if let Some(lam) = lam.as_deref_mut() {
                    lam[i] = lam_c;
                }
            }
            for gate in [F, I, O, C] {
                let dag = &da[gate * nh..(gate + 1) * nh];
                self.gate_gradient(gate, dag, step.u, h, grad);
                if let Some(lam) = lam.as_deref_mut() {
                    let r = self.u(gate);
                    gemv_t_acc(&theta[r..r + nh * nh], dag, &mut lam[nh..]);
                }
            }
        }
        if let Some(dy) = dy {
            self.readout_adjoint(theta, h, dy, grad, lam.map(|lam| &mut lam[nh..]));
        }
    }

    fn loss_and_gradient_sweep(&self, ws: &mut Workspace, fit: &Fit<'_>, grad: &mut [f64]) -> f64 {
        self.loss_and_gradient_batched(ws, fit, grad)
    }
    fn window_jacobian_sweep(&self, ws: &mut Workspace, seq: Checked<'_>, jac: &mut WindowJacobian) {
        self.window_jacobian_batched(ws, seq, jac);
    }
    fn scratch_len(&self) -> usize {
        4 * self.config.hidden
    }
}
