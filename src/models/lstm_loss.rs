//! LSTM loss gradient with the non-recurrent work moved into matrix products.
//!
//! Offline training evaluates this on long sequences many times, so it is
//! worth more than the generic step-by-step sweep. Only `U h_k` and the
//! adjoint `Uᵀ δa_k` are truly sequential. The input terms `W u_k + b` of all
//! samples are one product before the forward sweep, and the weight gradients
//! `Σ_k δa_k [u_k; h_k]ᵀ` and `Σ_k δy_k h_kᵀ` are products after the backward
//! sweep, once every `δa_k` is stored.

use nalgebra::DMatrixView;

use super::backprop::{ensure_shape, BatchBuffers, Checked, Fit};
use super::equations::Equations;
use super::gated::GatedLayout;
use super::linalg::{axpy, dot};
use super::lstm::{Lstm, C, F, I, O};
use super::lstm_grad::unit_adjoint;
use super::traits::Workspace;

impl Lstm {
    /// Loss and gradient of a checked sequence, `grad` overwritten; same
    /// result as `backprop::loss_and_gradient`.
    pub(crate) fn loss_and_gradient_batched(
        &self,
        ws: &mut Workspace,
        fit: &Fit<'_>,
        grad: &mut [f64],
    ) -> f64 {
        let Fit { seq: Checked { x0, inputs, samples }, targets, washout } = *fit;
        let (nu, nh, ny) = (self.base.n_inputs, self.config.hidden, self.base.n_outputs);
        let (g, nx, nc) = (4 * nh, 2 * nh, 5 * nh);
        let theta = &self.base.theta;
        let Workspace { states, outputs, cache, lam, batch, .. } = ws;
        let BatchBuffers { p: da, weights: w_rec, w_in, pre, dy, g_in, g_rec, g_out, .. } = batch;
        states.resize((samples + 1) * nx, 0.0);
        outputs.resize(samples * ny, 0.0);
        cache.resize(samples * nc, 0.0);
        lam.resize(nx, 0.0);

        // Stacked gate weights [W_f; W_i; W_o; W_c] and [U_f; …; U_c].
        ensure_shape(w_in, g, nu);
        ensure_shape(w_rec, g, nh);
        for gate in [F, I, O, C] {
            let (w, u) = (self.w(gate), self.u(gate));
            for i in 0..nh {
                for j in 0..nu {
                    w_in[(gate * nh + i, j)] = theta[w + i * nu + j];
                }
                for l in 0..nh {
                    w_rec[(gate * nh + i, l)] = theta[u + i * nh + l];
                }
            }
        }
        ensure_shape(pre, g, samples);
        let u_cols = DMatrixView::from_slice(inputs, nu, samples);
        pre.gemm(1.0, &*w_in, &u_cols, 0.0);

        states[..nx].copy_from_slice(x0);
        for k in 0..samples {
            let (done, rest) = states.split_at_mut((k + 1) * nx);
            let x = &done[k * nx..];
            self.readout(x, &mut outputs[k * ny..(k + 1) * ny]);
            let step_cache = &mut cache[k * nc..(k + 1) * nc];
            let a = &mut step_cache[..g];
            a.copy_from_slice(pre.column(k).as_slice());
            for gate in [F, I, O, C] {
                let b = self.b(gate);
                axpy(1.0, &theta[b..b + nh], &mut a[gate * nh..(gate + 1) * nh]);
            }
            for (l, hl) in x[nh..nx].iter().enumerate() {
                axpy(*hl, w_rec.column(l).as_slice(), a);
            }
            self.activate(&x[..nh], step_cache, &mut rest[..nx]);
        }

        let count = ((samples - washout) * ny) as f64;
        let scale = 2.0 / count;
        let mut loss = 0.0;
        ensure_shape(dy, ny, samples);
        let dy_s = dy.as_mut_slice();
        dy_s[..washout * ny].fill(0.0);
        for ((d, p), t) in
            dy_s[washout * ny..].iter_mut().zip(&outputs[washout * ny..]).zip(&targets[washout * ny..])
        {
            loss += (p - t) * (p - t);
            *d = scale * (p - t);
        }
        loss /= count;

        ensure_shape(da, g, samples);
        let (lc, lh) = lam.split_at_mut(nh);
        lc.fill(0.0);
        lh.fill(0.0);
        let uy = self.uy();
        for k in (0..samples).rev() {
            let step_cache = &cache[k * nc..(k + 1) * nc];
            let c = &states[k * nx..k * nx + nh];
            let da_k = &mut da.as_mut_slice()[k * g..(k + 1) * g];
            for i in 0..nh {
                let (da_i, lam_c) = unit_adjoint(step_cache, nh, i, c[i], lc[i], lh[i]);
                for gate in [F, I, O, C] {
                    da_k[gate * nh + i] = da_i[gate];
                }
                lc[i] = lam_c;
            }
            for (l, v) in lh.iter_mut().enumerate() {
                *v = dot(w_rec.column(l).as_slice(), da_k);
            }
            for (j, d) in dy_s[k * ny..(k + 1) * ny].iter().enumerate() {
                axpy(*d, &theta[uy + j * nh..uy + (j + 1) * nh], lh);
            }
        }

        // Weight gradients as products over the whole sequence.
        let u_rows = DMatrixView::from_slice_with_strides(inputs, samples, nu, nu, 1);
        let h_rows = DMatrixView::from_slice_with_strides(&states[nh..], samples, nh, nx, 1);
        ensure_shape(g_in, g, nu);
        ensure_shape(g_rec, g, nh);
        ensure_shape(g_out, ny, nh);
        g_in.gemm(1.0, &*da, &u_rows, 0.0);
        g_rec.gemm(1.0, &*da, &h_rows, 0.0);
        g_out.gemm(1.0, &*dy, &h_rows, 0.0);
        for gate in [F, I, O, C] {
            let (w, u, b) = (self.w(gate), self.u(gate), self.b(gate));
            for i in 0..nh {
                let row = gate * nh + i;
                for j in 0..nu {
                    grad[w + i * nu + j] = g_in[(row, j)];
                }
                for l in 0..nh {
                    grad[u + i * nh + l] = g_rec[(row, l)];
                }
                grad[b + i] = 0.0;
            }
        }
        for col in da.column_iter() {
            for gate in [F, I, O, C] {
                let b = self.b(gate);
                axpy(1.0, &col.as_slice()[gate * nh..(gate + 1) * nh], &mut grad[b..b + nh]);
            }
        }
        let by = self.by();
        for j in 0..ny {
            for i in 0..nh {
                grad[uy + j * nh + i] = g_out[(j, i)];
            }
        }
        for j in 0..ny {
            grad[by + j] = dy.row(j).sum();
        }
        loss
    }
}

#[cfg(test)]
mod tests {
    use super::super::backprop;
    use super::super::init::SplitMix64;
    use super::super::testing::{random_vec, rel_err};
    use super::super::{LstmConfig, RecurrentModel, SequenceData};
    use super::*;

    #[test]
    fn batched_matches_step_by_step_sweep() {
        let mut rng = SplitMix64::new(12);
        for (hidden, nu, ny, samples, washout) in [(3, 2, 2, 1, 0), (4, 3, 1, 7, 2), (10, 6, 4, 300, 50)] {
            let mut model = Lstm::new(LstmConfig { hidden }, nu, ny, 3).expect("lstm");
            let theta = random_vec(&mut rng, model.n_params(), 0.8);
            model.set_params(&theta).expect("params");
            let x0 = random_vec(&mut rng, 2 * hidden, 0.8);
            let inputs = random_vec(&mut rng, samples * nu, 1.0);
            let targets = random_vec(&mut rng, samples * ny, 1.0);
            let mut ws = Workspace::new();
            let mut fast = vec![0.0; model.n_params()];
            let mut slow = vec![0.0; model.n_params()];
            let seq = SequenceData { x0: &x0, inputs: &inputs, targets: &targets };
            let fit = Fit::new(&model, seq, washout, fast.len()).expect("checked");
            for _ in 0..2 {
                let lf = model.loss_and_gradient_batched(&mut ws, &fit, &mut fast);
                let ls = backprop::loss_and_gradient(&model, &mut ws, &fit, &mut slow);
                assert!((lf - ls).abs() <= 1e-13 * ls.abs());
                assert!(rel_err(&fast, &slow) < 1e-12);
            }
        }
    }
}
