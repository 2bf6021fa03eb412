//! A primal active-set method for the small convex QP of each Gauss-Newton iteration:
//! min ½ pᵀ H p + gᵀ p subject to G p ≤ b, with H positive definite and b ≥ 0.
//!
//! A primal method starts from a feasible point (p = 0, the current iterate) and keeps every
//! iterate feasible: each step is cut short by the first constraint it would cross, which then
//! joins the working set, and a constraint leaves it when its multiplier says so (Nocedal and
//! Wright, *Numerical Optimization*, Algorithm 16.3). The objective never increases, so a solve
//! stopped by its iteration budget still returns a feasible point no worse than the start.
//! With Nc · n_mv ≈ 20 variables, each iteration is one dense KKT solve of at most 2 n unknowns.

use nalgebra::{DMatrix, DVector};

/// What a QP solve returned.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct QpOutcome {
    /// The last iterate, feasible.
    pub(crate) p: Vec<f64>,
    /// Active-set iterations.
    pub(crate) iterations: usize,
    /// True if the KKT conditions hold at `p`; false if the budget ran out first.
    pub(crate) optimal: bool,
}

/// The KKT system of the working set could not be solved (H not positive definite on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct SingularKkt;

const STEP_TOLERANCE: f64 = 1e-12;
const MULTIPLIER_TOLERANCE: f64 = 1e-10;
const DIRECTION_EPSILON: f64 = 1e-14;

fn dot_row(g: &DMatrix<f64>, i: usize, v: &[f64]) -> f64 {
    v.iter().enumerate().map(|(j, x)| g[(i, j)] * x).sum()
}

/// Solves the QP above from p = 0, with at most `max_iterations` working-set changes.
///
/// # Errors
/// [`SingularKkt`] if a KKT system is singular.
pub(crate) fn solve(
    h: &DMatrix<f64>,
    g: &[f64],
    a: &DMatrix<f64>,
    b: &[f64],
    max_iterations: usize,
) -> Result<QpOutcome, SingularKkt> {
    let n = g.len();
    let mut p = vec![0.0; n];
    let mut working: Vec<usize> = Vec::new();
    for iteration in 1..=max_iterations {
        // Equality-constrained step s from p: H s + G_Wᵀ λ = −(H p + g), G_W s = 0.
        let w = working.len();
        let mut kkt = DMatrix::<f64>::zeros(n + w, n + w);
        kkt.view_mut((0, 0), (n, n)).copy_from(h);
        for (r, &i) in working.iter().enumerate() {
            for j in 0..n {
                kkt[(n + r, j)] = a[(i, j)];
                kkt[(j, n + r)] = a[(i, j)];
            }
        }
        let hp = h * DVector::from_column_slice(&p);
        let mut rhs = DVector::<f64>::zeros(n + w);
        for j in 0..n {
            rhs[j] = -(hp[j] + g[j]);
        }
        let sol = kkt.lu().solve(&rhs).ok_or(SingularKkt)?;
        if sol.iter().any(|v| !v.is_finite()) {
            return Err(SingularKkt);
        }
        let s: Vec<f64> = sol.rows(0, n).iter().copied().collect();
        let scale = 1.0 + p.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if s.iter().all(|v| v.abs() <= STEP_TOLERANCE * scale) {
            // At the working set's minimiser: optimal if no multiplier is negative.
            let most_negative = (0..w).map(|r| (r, sol[n + r])).min_by(|x, y| x.1.total_cmp(&y.1));
            match most_negative {
                Some((r, lambda)) if lambda < -MULTIPLIER_TOLERANCE => {
                    working.remove(r);
                }
                _ => return Ok(QpOutcome { p, iterations: iteration, optimal: true }),
            }
            continue;
        }
        // Longest feasible fraction of the step, and the constraint that stops it.
        let mut alpha = 1.0;
        let mut blocking = None;
        for (i, &bi) in b.iter().enumerate() {
            if working.contains(&i) {
                continue;
            }
            let gs = dot_row(a, i, &s);
            if gs > DIRECTION_EPSILON {
                let slack = (bi - dot_row(a, i, &p)).max(0.0);
                let ratio = slack / gs;
                if ratio < alpha {
                    alpha = ratio;
                    blocking = Some(i);
                }
            }
        }
        for (pj, sj) in p.iter_mut().zip(&s) {
            *pj += alpha * sj;
        }
        if let Some(i) = blocking {
            working.push(i);
        }
    }
    Ok(QpOutcome { p, iterations: max_iterations, optimal: false })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unconstrained_minimum_inside_the_box_is_the_newton_step() {
        let h = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let g = [-1.0, -1.0];
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        let out = solve(&h, &g, &a, &[10.0, 10.0], 50).unwrap();
        let exact = h.lu().solve(&DVector::from_column_slice(&[1.0, 1.0])).unwrap();
        assert!(out.optimal);
        assert!((out.p[0] - exact[0]).abs() < 1e-12 && (out.p[1] - exact[1]).abs() < 1e-12);
    }

    #[test]
    fn a_binding_bound_is_met_exactly_and_the_rest_minimised() {
        // min (p0 − 2)² + (p1 − 2)² s.t. p0 + p1 ≤ 1: the answer is (0.5, 0.5).
        let h = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 2.0]);
        let a = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let out = solve(&h, &[-4.0, -4.0], &a, &[1.0], 50).unwrap();
        assert!(out.optimal);
        assert!((out.p[0] - 0.5).abs() < 1e-12 && (out.p[1] - 0.5).abs() < 1e-12, "{:?}", out.p);
    }

    #[test]
    fn a_budget_of_one_iteration_stops_feasible() {
        let h = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 2.0]);
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 1.0, 1.0, 0.0, 0.0, 1.0]);
        let b = [1.0, 0.2, 0.9];
        let out = solve(&h, &[-4.0, -4.0], &a, &b, 1).unwrap();
        for (i, bi) in b.iter().enumerate() {
            assert!(dot_row(&a, i, &out.p) <= bi + 1e-15);
        }
    }
}
