//! The gradient of the LSTM's δISS residual with respect to Θ, for the training penalty.
//!
//! The residual is a smooth function of eight scalars: the gate bounds ‖[W_g U_g b_g]‖∞ for
//! g ∈ {f, i, o, c} and the spectral norms ‖U_g‖₂. Each scalar has a simple gradient: a row
//! bound's is the sign pattern of its largest row, a spectral norm's is u₁v₁ᵀ, the outer product
//! of the top singular vectors. The chain rule through the eight scalars then costs four small
//! SVDs instead of a finite difference per weight.

use super::gated::GatedLayout;
use super::linalg::{gate_row_bound, sigmoid};
use super::lstm::{Lstm, C, F, I, O};
use nalgebra::DMatrix;

/// The residual as a function of the eight scalars [bound_f, bound_i, bound_o, bound_c,
/// ‖U_f‖, ‖U_i‖, ‖U_c‖, ‖U_o‖]; the same formula as `Lstm::delta_iss_residual`.
fn residual_of(s: &[f64; 8]) -> f64 {
    let (sf, si, so, phi_c) = (sigmoid(s[0]), sigmoid(s[1]), sigmoid(s[2]), s[3].tanh());
    let (nf, ni, nc, no) = (s[4], s[5], s[6], s[7]);
    let phi = (si * phi_c / (1.0 - sf)).tanh();
    let alpha = 0.25 * nf * si * phi_c / (1.0 - sf) + si * nc + 0.25 * ni * phi_c;
    -1.0 + sf + so * alpha + 0.25 * phi * no - 0.25 * sf * phi * no
}

/// ∂residual/∂s by central differences on the eight-scalar formula (cheap and exact to ~1e-9
/// relative; the per-weight derivatives below are analytic).
fn scalar_gradient(s: &[f64; 8]) -> [f64; 8] {
    std::array::from_fn(|j| {
        let h = 1e-6 * s[j].abs().max(1.0);
        let (mut up, mut down) = (*s, *s);
        up[j] += h;
        down[j] -= h;
        (residual_of(&up) - residual_of(&down)) / (2.0 * h)
    })
}

impl Lstm {
    /// Gradient of [`Lstm::delta_iss_residual`] with respect to Θ. Where a maximum is tied or
    /// the top singular value repeated, one subgradient is returned.
    pub(crate) fn delta_iss_gradient(&self) -> Vec<f64> {
        let (nu, nh) = (self.base.n_inputs, self.config.hidden);
        let t = &self.base.theta;
        let mut s = [0.0; 8];
        let mut grad = vec![0.0; t.len()];
        let gates = [F, I, O, C];
        for (k, &g) in gates.iter().enumerate() {
            s[k] = gate_row_bound(
                &t[self.w(g)..self.u(g)],
                nu,
                &t[self.u(g)..self.b(g)],
                nh,
                &t[self.b(g)..self.b(g) + nh],
            );
        }
        let norm_gates = [F, I, C, O];
        let mut svds = Vec::with_capacity(4);
        for (k, &g) in norm_gates.iter().enumerate() {
            let u = DMatrix::from_row_slice(nh, nh, &t[self.u(g)..self.b(g)]);
            let svd = u.svd(true, true);
            let top = svd.singular_values.imax();
            s[4 + k] = svd.singular_values[top];
            svds.push((svd, top));
        }
        let ds = scalar_gradient(&s);
        // Row bounds: the sign pattern of the largest row of [W U b].
        for (k, &g) in gates.iter().enumerate() {
            let row_sum = |i: usize| {
                t[self.w(g) + i * nu..self.w(g) + (i + 1) * nu].iter().map(|v| v.abs()).sum::<f64>()
                    + t[self.u(g) + i * nh..self.u(g) + (i + 1) * nh].iter().map(|v| v.abs()).sum::<f64>()
                    + t[self.b(g) + i].abs()
            };
            let row = (0..nh).max_by(|&a, &b| row_sum(a).total_cmp(&row_sum(b))).unwrap_or(0);
            let indices = (self.w(g) + row * nu..self.w(g) + (row + 1) * nu)
                .chain(self.u(g) + row * nh..self.u(g) + (row + 1) * nh)
                .chain([self.b(g) + row]);
            for j in indices {
                grad[j] += ds[k] * t[j].signum() * f64::from(u8::from(t[j] != 0.0));
            }
        }
        // Spectral norms: u₁ v₁ᵀ, laid out row-major like U.
        for (k, (&g, (svd, top))) in norm_gates.iter().zip(&svds).enumerate() {
            let (Some(u), Some(v_t)) = (&svd.u, &svd.v_t) else { continue };
            for r in 0..nh {
                for c in 0..nh {
                    grad[self.u(g) + r * nh + c] += ds[4 + k] * u[(r, *top)] * v_t[(*top, c)];
                }
            }
        }
        grad
    }
}

#[cfg(test)]
mod tests {
    use super::super::{LstmConfig, RecurrentModel};
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        for seed in [1, 2, 3] {
            let mut model = Lstm::new(LstmConfig { hidden: 5 }, 3, 2, seed).unwrap();
            // Push the forget gate's bound away from 0 so that 1 − σ̄_f stays clear of 0.
            let theta: Vec<f64> = model.params().iter().map(|v| 0.7 * v).collect();
            model.set_params(&theta).unwrap();
            let grad = model.delta_iss_gradient();
            for j in 0..theta.len() {
                let h = 1e-6;
                let (mut up, mut down) = (model.clone(), model.clone());
                let mut t = theta.clone();
                t[j] += h;
                up.set_params(&t).unwrap();
                t[j] -= 2.0 * h;
                down.set_params(&t).unwrap();
                let fd = (up.delta_iss_residual() - down.delta_iss_residual()) / (2.0 * h);
                assert!(
                    (fd - grad[j]).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "seed {seed}, weight {j}: {fd} vs {}",
                    grad[j]
                );
            }
        }
    }
}
