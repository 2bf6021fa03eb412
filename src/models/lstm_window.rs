//! Window Jacobian of the LSTM with all reverse sweeps batched.
//!
//! The moving-horizon solver needs `∂ŷ/∂Θ` for every output of a short window
//! in real time. One reverse sweep per output row is the right asymptotic
//! choice (`T · n_y` rows versus 724 parameters), and here all those sweeps
//! run together so the arithmetic becomes matrix products:
//!
//! * rows are ordered by sample, so at step `k` the rows still propagating
//!   form a contiguous block, and their recurrent adjoints come from one
//!   product `Λ_h = ΔA · [U_f; U_i; U_o; U_c]`;
//! * each gate row only drives its unit, so the gate-weight gradient of row
//!   `r` is `Σ_k δa_{r,k} ⊗ [u_k; h_k; 1]`. Storing every `δa_{r,k}` and
//!   multiplying once by the stacked `[u_k; h_k; 1]` gives all of them, laid
//!   out so that each parameter's column of `∂ŷ/∂Θ` is one contiguous copy.

use super::backprop::{ensure_shape, forward_pass, BatchBuffers, Checked};
use super::gated::GatedLayout;
use super::lstm::{cached_unit, Lstm, C, F, I, O};
use super::traits::{WindowJacobian, Workspace};
use nalgebra::DMatrixView;

impl Lstm {
    /// Batched reverse-mode window Jacobian of a checked sequence; same
    /// result as the generic per-row sweep in `backprop::window_jacobian`.
    pub(crate) fn window_jacobian_batched(
        &self,
        ws: &mut Workspace,
        seq: Checked<'_>,
        jac: &mut WindowJacobian,
    ) {
        forward_pass(self, ws, seq);
        let Checked { inputs, samples, .. } = seq;
        let (nu, nh, ny) = (self.base.n_inputs, self.config.hidden, self.base.n_outputs);
        let (np, g, nx, nz, rows) = (self.base.theta.len(), 4 * nh, 2 * nh, nu + nh + 1, samples * ny);
        let theta = &self.base.theta;
        ensure_shape(&mut jac.d_theta, rows, np);
        ensure_shape(&mut jac.d_x0, rows, nx);
        jac.outputs.clear();
        jac.outputs.extend_from_slice(&ws.outputs);

        let Workspace { states, cache, batch, .. } = ws;
        let BatchBuffers { p, lam_a: lc, lam_b: lh, weights, z, o, .. } = batch;
        ensure_shape(p, g * rows, samples);
        ensure_shape(lc, rows, nh);
        ensure_shape(lh, rows, nh);
        ensure_shape(weights, g, nh);
        for gate in [F, I, O, C] {
            let u = self.u(gate);
            for i in 0..nh {
                for l in 0..nh {
                    weights[(gate * nh + i, l)] = theta[u + i * nh + l];
                }
            }
        }
        ensure_shape(z, samples, nz);
        for k in 0..samples {
            let h = &states[k * nx + nh..(k + 1) * nx];
            for (j, v) in inputs[k * nu..(k + 1) * nu].iter().chain(h).enumerate() {
                z[(k, j)] = *v;
            }
            z[(k, nz - 1)] = 1.0;
        }

        let uy = self.uy();
        for k in (0..samples).rev() {
            // Rows whose output comes after step k carry an adjoint of x_{k+1}.
            let r0 = ((k + 1) * ny).min(rows);
            let col = &mut p.as_mut_slice()[k * g * rows..(k + 1) * g * rows];
            // Rows that have not started yet contribute nothing at step k.
            for block in col.chunks_exact_mut(rows) {
                block[..r0].fill(0.0);
            }
            if r0 < rows {
                let step_cache = &cache[k * 5 * nh..(k + 1) * 5 * nh];
                let c = &states[k * nx..k * nx + nh];
                let lc_s = lc.as_mut_slice();
                let lh_s = lh.as_slice();
                for i in 0..nh {
                    let [f, ig, og, ct, tc] = cached_unit(step_cache, nh, i);
                    let kh = og * (1.0 - tc * tc);
                    let ko = tc * og * (1.0 - og);
                    let kf = c[i] * f * (1.0 - f);
                    let ki = ct * ig * (1.0 - ig);
                    let kc = ig * (1.0 - ct * ct);
                    for r in r0..rows {
                        let lh_r = lh_s[i * rows + r];
                        let dcn = lc_s[i * rows + r] + lh_r * kh;
                        col[(O * nh + i) * rows + r] = lh_r * ko;
                        col[(F * nh + i) * rows + r] = dcn * kf;
                        col[(I * nh + i) * rows + r] = dcn * ki;
                        col[(C * nh + i) * rows + r] = dcn * kc;
                        lc_s[i * rows + r] = dcn * f;
                    }
                }
                let active = rows - r0;
                let da = DMatrixView::from_slice_with_strides(&col[r0..], active, g, 1, rows);
                lh.view_mut((r0, 0), (active, nh)).gemm(1.0, &da, &*weights, 0.0);
            }
            // Rows whose output is y_k start here: ∂y_j/∂h = U_y[j, :].
            for j in 0..ny {
                let r = k * ny + j;
                for i in 0..nh {
                    lc[(r, i)] = 0.0;
                    lh[(r, i)] = theta[uy + j * nh + i];
                }
            }
        }
        jac.d_x0.columns_mut(0, nh).copy_from(&*lc);
        jac.d_x0.columns_mut(nh, nh).copy_from(&*lh);

        ensure_shape(o, g * rows, nz);
        o.gemm(1.0, &*p, &*z, 0.0);
        let o_s = o.as_slice();
        let d = jac.d_theta.as_mut_slice();
        for gate in [F, I, O, C] {
            let (w, u, b) = (self.w(gate), self.u(gate), self.b(gate));
            for i in 0..nh {
                let block = (gate * nh + i) * rows;
                for j in 0..nz {
                    let param = if j < nu {
                        w + i * nu + j
                    } else if j < nu + nh {
                        u + i * nh + (j - nu)
                    } else {
                        b + i
                    };
                    let src = &o_s[j * g * rows + block..j * g * rows + block + rows];
                    d[param * rows..(param + 1) * rows].copy_from_slice(src);
                }
            }
        }
        d[uy * rows..].fill(0.0);
        let by = self.by();
        for k in 0..samples {
            let h = &states[k * nx + nh..(k + 1) * nx];
            for j in 0..ny {
                let r = k * ny + j;
                for (i, hi) in h.iter().enumerate() {
                    d[(uy + j * nh + i) * rows + r] = *hi;
                }
                d[(by + j) * rows + r] = 1.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::backprop;
    use super::super::init::SplitMix64;
    use super::super::testing::random_vec;
    use super::super::{LstmConfig, RecurrentModel};
    use super::*;

    #[test]
    fn batched_matches_per_row_sweeps() {
        let mut rng = SplitMix64::new(11);
        for (hidden, nu, ny, samples) in [(3, 2, 2, 1), (4, 3, 1, 5), (10, 6, 4, 11), (10, 6, 4, 21)] {
            let mut model = Lstm::new(LstmConfig { hidden }, nu, ny, 3).expect("lstm");
            let theta = random_vec(&mut rng, model.n_params(), 0.8);
            model.set_params(&theta).expect("params");
            let x0 = random_vec(&mut rng, 2 * hidden, 0.8);
            let inputs = random_vec(&mut rng, samples * nu, 1.0);
            let mut ws = Workspace::new();
            let mut fast = WindowJacobian::empty();
            let mut slow = WindowJacobian::empty();
            // Twice, so reused buffers are exercised too.
            let seq = Checked::new(&model, &x0, &inputs).expect("checked");
            for _ in 0..2 {
                model.window_jacobian_batched(&mut ws, seq, &mut fast);
                backprop::window_jacobian(&model, &mut ws, seq, &mut slow);
                assert_eq!(fast.outputs, slow.outputs);
                let dt = (&fast.d_theta - &slow.d_theta).abs().max();
                let dx = (&fast.d_x0 - &slow.d_x0).abs().max();
                assert!(dt < 1e-12 && dx < 1e-12, "{dt} {dx}");
            }
        }
    }
}
