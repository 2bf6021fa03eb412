//! Vector-Jacobian product of one GRU step, for backpropagation through time.
//!
//! As for the LSTM, every gate row only drives its own unit, so the
//! Θ-gradient is one rank-one update per gate; the only coupling is through
//! `U_r (f∘x)`, handled by one transposed product.

use super::equations::{Adjoints, StepAdjoint, StepData};
use super::gated::GatedLayout;
use super::gru::{Gru, FG, R, Z};
use super::linalg::gemv_t_acc;

impl StepAdjoint for Gru {
    fn backward_step(&self, step: StepData<'_>, adj: Adjoints<'_>, grad: &mut [f64], scratch: &mut [f64]) {
        let Adjoints { lam_next, dy, mut lam } = adj;
        let theta = &self.base.theta;
        let (x, nh) = (step.x, self.hidden());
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
                let state_arg = if gate == R { fx } else { &x[..nh] };
                self.gate_gradient(gate, &da[gate * nh..(gate + 1) * nh], step.u, state_arg, grad);
            }
        }
        if let Some(dy) = dy {
            self.readout_adjoint(theta, &x[..nh], dy, grad, lam);
        }
    }

    fn scratch_len(&self) -> usize {
        4 * self.config.hidden
    }
}
