//! Vector-Jacobian product of one GRU step, for backpropagation through time.
//!
//! As for the LSTM, every gate row only drives its own unit, so the
//! Θ-gradient is one rank-one update per gate; the only coupling is through
//! `U_r (f∘x)`, handled by one transposed product.

use super::backprop::{StepAdjoint, StepData};
use super::gated::GatedLayout;
use super::gru::{Gru, FG, R, Z};
use super::linalg::{axpy, gemv_t_acc, ger_acc};
use super::traits::RecurrentModel;

impl StepAdjoint for Gru {
    fn cache_len(&self) -> usize {
        4 * self.hidden()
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
        let x = step.x;
        if let Some(lam) = lam.as_deref_mut() {
            lam.fill(0.0);
        }
        if let Some(ln) = lam_next {
            let cache = step.cache;
            let (z, f, r, fx) =
                (&cache[..nh], &cache[nh..2 * nh], &cache[2 * nh..3 * nh], &cache[3 * nh..4 * nh]);
            let (da, dfx) = scratch[..4 * nh].split_at_mut(3 * nh);
            for i in 0..nh {
                da[Z * nh + i] = ln[i] * (x[i] - r[i]) * z[i] * (1.0 - z[i]);
                da[R * nh + i] = ln[i] * (1.0 - z[i]) * (1.0 - r[i] * r[i]);
            }
            dfx.fill(0.0);
            let ur = self.u(R);
            gemv_t_acc(&theta[ur..ur + nh * nh], &da[R * nh..(R + 1) * nh], dfx);
            for i in 0..nh {
                da[FG * nh + i] = dfx[i] * x[i] * f[i] * (1.0 - f[i]);
            }
            if let Some(lam) = lam.as_deref_mut() {
                for i in 0..nh {
                    lam[i] = ln[i] * z[i] + dfx[i] * f[i];
                }
                for gate in [Z, FG] {
                    let r = self.u(gate);
                    gemv_t_acc(&theta[r..r + nh * nh], &da[gate * nh..(gate + 1) * nh], lam);
                }
            }
            for gate in [Z, FG, R] {
                let dag = &da[gate * nh..(gate + 1) * nh];
                let (w, r, b) = (self.w(gate), self.u(gate), self.b(gate));
                let state_arg = if gate == R { fx } else { &x[..nh] };
                ger_acc(&mut grad[w..w + nh * nu], dag, step.u);
                ger_acc(&mut grad[r..r + nh * nh], dag, state_arg);
                axpy(1.0, dag, &mut grad[b..b + nh]);
            }
        }
        if let Some(dy) = dy {
            let ny = self.n_outputs();
            let (uy, by) = (self.uy(), self.by());
            ger_acc(&mut grad[uy..uy + ny * nh], dy, &x[..nh]);
            axpy(1.0, dy, &mut grad[by..by + ny]);
            if let Some(lam) = lam {
                gemv_t_acc(&theta[uy..uy + ny * nh], dy, lam);
            }
        }
    }
}
