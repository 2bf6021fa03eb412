//! Small dense kernels on row-major slices, shared by the model families.
//!
//! The models keep their weights in one flat parameter vector (that is what
//! the solvers update), so the hot loops work on sub-slices of it directly
//! rather than copying blocks into `nalgebra` matrices at every step.
//! `nalgebra` is still used where a factorisation or a norm is needed.

use nalgebra::DMatrix;

/// Logistic sigmoid.
#[inline]
pub(crate) fn sigmoid(a: f64) -> f64 {
    1.0 / (1.0 + (-a).exp())
}

/// Hyperbolic tangent through one `exp`.
///
/// glibc's `tanh` goes through `expm1` and costs several times an `exp`;
/// it was half of the LSTM step time. `(1 − e)/(1 + e)` with
/// `e = exp(−2|a|)` has an absolute error of a few ulps of 1, and near zero,
/// where that formula cancels, the odd Taylor series takes over.
#[inline]
pub(crate) fn tanh(a: f64) -> f64 {
    let m = a.abs();
    if m < 1e-3 {
        let a2 = a * a;
        return a * (1.0 - a2 * (1.0 / 3.0 - a2 * (2.0 / 15.0)));
    }
    let e = (-2.0 * m).exp();
    ((1.0 - e) / (1.0 + e)).copysign(a)
}

/// `y += A x` with `A` of shape `rows x x.len()`, row-major.
#[inline]
pub(crate) fn gemv_acc(a: &[f64], x: &[f64], y: &mut [f64]) {
    let cols = x.len();
    for (row, yi) in a.chunks_exact(cols).zip(y.iter_mut()) {
        *yi += dot(row, x);
    }
}

/// `y += Aᵀ x` with `A` of shape `x.len() x y.len()`, row-major.
#[inline]
pub(crate) fn gemv_t_acc(a: &[f64], x: &[f64], y: &mut [f64]) {
    let cols = y.len();
    for (row, &xi) in a.chunks_exact(cols).zip(x.iter()) {
        axpy(xi, row, y);
    }
}

/// `A += x yᵀ` with `A` of shape `x.len() x y.len()`, row-major.
#[inline]
pub(crate) fn ger_acc(a: &mut [f64], x: &[f64], y: &[f64]) {
    let cols = y.len();
    for (row, &xi) in a.chunks_exact_mut(cols).zip(x.iter()) {
        axpy(xi, y, row);
    }
}

/// Dot product over the common length.
///
/// Four independent partial sums: a single running sum makes every
/// multiply-add wait for the previous one, and for the short rows of these
/// models that latency chain, not arithmetic, dominates a step.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (p, q) in ca.zip(cb) {
        acc[0] += p[0] * q[0];
        acc[1] += p[1] * q[1];
        acc[2] += p[2] * q[2];
        acc[3] += p[3] * q[3];
    }
    let tail: f64 = ra.iter().zip(rb).map(|(p, q)| p * q).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `y += alpha x`.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Runs `f` on a zeroed scratch buffer of length `n`, on the stack when it is
/// small, so single-step calls of small models do not touch the allocator.
pub(crate) fn with_scratch<R>(n: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    const STACK: usize = 256;
    if n <= STACK {
        let mut buf = [0.0; STACK];
        f(&mut buf[..n])
    } else {
        f(&mut vec![0.0; n])
    }
}

/// Row-major slice as an `nalgebra` matrix.
pub(crate) fn to_matrix(a: &[f64], rows: usize, cols: usize) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, a)
}

/// Largest singular value ‖A‖₂ of a row-major matrix.
pub(crate) fn spectral_norm(a: &[f64], rows: usize, cols: usize) -> f64 {
    if rows == 0 || cols == 0 {
        return 0.0;
    }
    to_matrix(a, rows, cols).singular_values().iter().fold(0.0, |m: f64, &s| m.max(s))
}

/// Induced ∞-norm (largest absolute row sum) of a row-major matrix.
pub(crate) fn inf_norm(a: &[f64], cols: usize) -> f64 {
    if cols == 0 {
        return 0.0;
    }
    a.chunks_exact(cols).map(|row| row.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// ‖[W U b]‖∞ for one gate: the largest absolute row sum of the stacked
/// input weights, recurrent weights and bias. With ‖u‖∞ ≤ 1 and ‖x‖∞ ≤ 1 it
/// bounds the gate pre-activation, which is what the δISS bounds need.
pub(crate) fn gate_row_bound(w: &[f64], nu: usize, u: &[f64], nx: usize, b: &[f64]) -> f64 {
    let mut best: f64 = 0.0;
    for (i, bi) in b.iter().enumerate() {
        let sw: f64 = w[i * nu..(i + 1) * nu].iter().map(|v| v.abs()).sum();
        let su: f64 = u[i * nx..(i + 1) * nx].iter().map(|v| v.abs()).sum();
        best = best.max(sw + su + bi.abs());
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_match_nalgebra() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2x3
        let x = [1.0, -1.0, 2.0];
        let mut y = [0.5, 0.0];
        gemv_acc(&a, &x, &mut y);
        assert_eq!(y, [0.5 + 5.0, 11.0]);
        let mut z = [0.0; 3];
        gemv_t_acc(&a, &[1.0, 2.0], &mut z);
        assert_eq!(z, [9.0, 12.0, 15.0]);
        let mut m = [0.0; 6];
        ger_acc(&mut m, &[1.0, 2.0], &[1.0, 0.0, -1.0]);
        assert_eq!(m, [1.0, 0.0, -1.0, 2.0, 0.0, -2.0]);
        assert!((spectral_norm(&[3.0, 0.0, 0.0, -4.0], 2, 2) - 4.0).abs() < 1e-12);
        assert!((inf_norm(&a, 3) - 15.0).abs() < 1e-12);
        for i in -4000..4000 {
            let x = f64::from(i) * 5e-3 + 1e-7;
            assert!((tanh(x) - x.tanh()).abs() <= 1e-15, "tanh({x})");
        }
        assert!((tanh(0.0009) - 0.0009f64.tanh()).abs() <= 1e-18);
        assert_eq!(tanh(800.0), 1.0);
        assert_eq!(tanh(-800.0), -1.0);
    }
}
