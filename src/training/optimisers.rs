//! First-order and quasi-Newton optimisers over a flat parameter vector.

/// Adam (Kingma & Ba 2015) with bias correction.
#[derive(Debug, Clone)]
pub struct Adam {
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
    beta1: f64,
    beta2: f64,
    epsilon: f64,
}

impl Adam {
    /// Fresh moments for `n` parameters, the usual β₁ = 0.9, β₂ = 0.999.
    pub fn new(n: usize) -> Self {
        Self { m: vec![0.0; n], v: vec![0.0; n], t: 0, beta1: 0.9, beta2: 0.999, epsilon: 1e-8 }
    }

    /// One step of size `learning_rate` along `grad`, applied to `theta`.
    pub fn step(&mut self, theta: &mut [f64], grad: &[f64], learning_rate: f64) {
        self.t += 1;
        let c1 = 1.0 - self.beta1.powi(self.t);
        let c2 = 1.0 - self.beta2.powi(self.t);
        for i in 0..theta.len() {
            self.m[i] = self.beta1 * self.m[i] + (1.0 - self.beta1) * grad[i];
            self.v[i] = self.beta2 * self.v[i] + (1.0 - self.beta2) * grad[i] * grad[i];
            let m_hat = self.m[i] / c1;
            let v_hat = self.v[i] / c2;
            theta[i] -= learning_rate * m_hat / (v_hat.sqrt() + self.epsilon);
        }
    }
}

/// Limited-memory BFGS direction from the last few (s, y) pairs (Nocedal & Wright, alg. 7.4).
#[derive(Debug, Clone)]
pub struct Lbfgs {
    memory: usize,
    pairs: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)>,
}

impl Lbfgs {
    /// Keeps `memory` pairs.
    pub fn new(memory: usize) -> Self {
        Self { memory, pairs: Default::default() }
    }

    /// Records a step `s = θ₊ − θ` with gradient change `y = g₊ − g`; pairs without positive
    /// curvature are skipped, which keeps the implied Hessian positive definite.
    pub fn push(&mut self, s: Vec<f64>, y: Vec<f64>) {
        let sy = dot(&s, &y);
        if sy <= 1e-12 * dot(&y, &y).max(f64::MIN_POSITIVE) {
            return;
        }
        if self.pairs.len() == self.memory {
            self.pairs.pop_front();
        }
        self.pairs.push_back((s, y, 1.0 / sy));
    }

    /// Forgets every pair (after a failed line search).
    pub fn reset(&mut self) {
        self.pairs.clear();
    }

    /// The descent direction −H g.
    pub fn direction(&self, grad: &[f64]) -> Vec<f64> {
        let mut q = grad.to_vec();
        let mut alphas = Vec::with_capacity(self.pairs.len());
        for (s, y, rho) in self.pairs.iter().rev() {
            let a = rho * dot(s, &q);
            axpy(&mut q, -a, y);
            alphas.push(a);
        }
        if let Some((s, y, _)) = self.pairs.back() {
            let gamma = dot(s, y) / dot(y, y);
            q.iter_mut().for_each(|v| *v *= gamma);
        }
        for ((s, y, rho), a) in self.pairs.iter().zip(alphas.into_iter().rev()) {
            let b = rho * dot(y, &q);
            axpy(&mut q, a - b, s);
        }
        q.iter_mut().for_each(|v| *v = -*v);
        q
    }
}

/// Where an L-BFGS descent stands: the point, the objective's value and its gradient there.
#[derive(Debug, Clone, PartialEq)]
pub struct LbfgsPoint {
    /// The point.
    pub theta: Vec<f64>,
    /// The objective's value there.
    pub value: f64,
    /// Its gradient there.
    pub gradient: Vec<f64>,
}

impl Lbfgs {
    /// One iteration from `point`: the L-BFGS direction (steepest descent, with the memory
    /// reset, where that direction does not descend), a strong Wolfe line search along it with
    /// at most `max_evaluations` calls of `eval` (the value and gradient at a point, `None`
    /// where the objective is not defined), and on success the new pair remembered and `point`
    /// moved. `false`, with `point` unchanged, when no acceptable step was found.
    pub fn iterate(
        &mut self,
        point: &mut LbfgsPoint,
        max_evaluations: usize,
        mut eval: impl FnMut(&[f64]) -> Option<(f64, Vec<f64>)>,
    ) -> bool {
        let mut direction = self.direction(&point.gradient);
        if dot(&point.gradient, &direction) >= 0.0 {
            self.reset();
            direction = point.gradient.iter().map(|v| -v).collect();
        }
        let at = |step: f64| {
            let mut trial = point.theta.clone();
            axpy(&mut trial, step, &direction);
            trial
        };
        let found = wolfe_line_search(point.value, &point.gradient, &direction, max_evaluations, |step| {
            eval(&at(step))
        });
        let Some(step) = found else { return false };
        let trial = at(step.step);
        let s = trial.iter().zip(&point.theta).map(|(a, b)| a - b).collect();
        let y = step.gradient.iter().zip(&point.gradient).map(|(a, b)| a - b).collect();
        self.push(s, y);
        *point = LbfgsPoint { theta: trial, value: step.value, gradient: step.gradient };
        true
    }
}

/// A point a line search accepted: step length, value and gradient there.
pub struct LineSearchStep {
    /// Step length along the direction.
    pub step: f64,
    /// Objective value.
    pub value: f64,
    /// Gradient.
    pub gradient: Vec<f64>,
}

/// Strong Wolfe line search (Nocedal & Wright, algorithms 3.5 and 3.6, bisection in the zoom)
/// along `direction` from a point with value `f0` and gradient `g0`. `eval(step)` returns the
/// value and gradient at that step, or `None` where the objective is not defined (non-finite).
/// The curvature condition keeps the L-BFGS pairs informative: with sufficient decrease alone,
/// short steps breed short steps. Returns `None` if no acceptable step is found in
/// `max_evaluations`.
pub fn wolfe_line_search(
    f0: f64,
    g0: &[f64],
    direction: &[f64],
    max_evaluations: usize,
    mut eval: impl FnMut(f64) -> Option<(f64, Vec<f64>)>,
) -> Option<LineSearchStep> {
    const C1: f64 = 1e-4;
    const C2: f64 = 0.9;
    let slope0 = dot(g0, direction);
    if slope0 >= 0.0 {
        return None;
    }
    // Each evaluation: value and directional slope, or None where undefined or not decreasing.
    let evaluations = std::cell::Cell::new(0);
    let mut probe = |step: f64| -> Option<(f64, f64, Vec<f64>)> {
        evaluations.set(evaluations.get() + 1);
        let (value, gradient) = eval(step)?;
        value.is_finite().then(|| (value, dot(&gradient, direction), gradient))
    };
    let sufficient = |step: f64, value: f64| value <= f0 + C1 * step * slope0;
    let curvature = |slope: f64| slope.abs() <= -C2 * slope0;

    // Bracketing: grow the step until the interval surely holds an acceptable point.
    let (mut lo, mut hi) = (0.0, f64::NAN);
    let mut lo_point: Option<LineSearchStep> = None;
    let mut f_lo = f0;
    let mut step = 1.0;
    while evaluations.get() < max_evaluations {
        let Some((value, slope, gradient)) = probe(step) else {
            hi = step;
            break;
        };
        if !sufficient(step, value) || (lo > 0.0 && value >= f_lo) {
            hi = step;
            break;
        }
        if curvature(slope) {
            return Some(LineSearchStep { step, value, gradient });
        }
        let point = LineSearchStep { step, value, gradient };
        if slope >= 0.0 {
            hi = lo;
            (lo, f_lo, lo_point) = (step, value, Some(point));
            break;
        }
        (lo, f_lo, lo_point) = (step, value, Some(point));
        step *= 2.0;
    }
    // Zoom: bisect the bracket, keeping at `lo` the best point with sufficient decrease.
    while evaluations.get() < max_evaluations && hi.is_finite() {
        let step = 0.5 * (lo + hi);
        match probe(step) {
            Some((value, slope, gradient)) if sufficient(step, value) && value < f_lo => {
                if curvature(slope) {
                    return Some(LineSearchStep { step, value, gradient });
                }
                if slope * (hi - lo) >= 0.0 {
                    hi = lo;
                }
                (lo, f_lo, lo_point) = (step, value, Some(LineSearchStep { step, value, gradient }));
            }
            _ => hi = step,
        }
    }
    // Out of evaluations: the best point with sufficient decrease still makes progress.
    lo_point
}

/// Σ aᵢ bᵢ.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// y ← y + a x.
pub fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    y.iter_mut().zip(x).for_each(|(yi, xi)| *yi += a * xi);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's function and its gradient.
    fn rosenbrock(x: &[f64]) -> (f64, Vec<f64>) {
        let (a, b) = (x[0], x[1]);
        let f = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
        (f, vec![-2.0 * (1.0 - a) - 400.0 * a * (b - a * a), 200.0 * (b - a * a)])
    }

    #[test]
    fn adam_descends_a_quadratic() {
        let mut theta = vec![3.0, -2.0];
        let mut adam = Adam::new(2);
        for _ in 0..2000 {
            let grad = vec![2.0 * theta[0], 20.0 * theta[1]];
            adam.step(&mut theta, &grad, 0.01);
        }
        assert!(theta.iter().all(|t| t.abs() < 1e-3), "{theta:?}");
    }

    #[test]
    fn lbfgs_recovers_the_newton_step_of_a_quadratic() {
        // f = ½ xᵀ A x with A = [[3, 1], [1, 2]]. The BFGS matrix satisfies the newest secant
        // condition H y = s exactly, and with A-conjugate steps (those of exact line searches) it
        // is A⁻¹ after two pairs.
        let a = |x: &[f64]| vec![3.0 * x[0] + x[1], x[0] + 2.0 * x[1]];
        let mut lbfgs = Lbfgs::new(5);
        lbfgs.push(vec![1.0, 0.0], a(&[1.0, 0.0]));
        let conjugate = [-1.0, 3.0]; // [1, 0] A [-1, 3]ᵀ = 0
        lbfgs.push(conjugate.to_vec(), a(&conjugate));
        let d = lbfgs.direction(&a(&conjugate));
        assert!((d[0] - 1.0).abs() < 1e-12 && (d[1] + 3.0).abs() < 1e-12, "secant: {d:?}");
        let d = lbfgs.direction(&a(&[0.7, -0.4]));
        assert!((d[0] + 0.7).abs() < 1e-12 && (d[1] - 0.4).abs() < 1e-12, "newton: {d:?}");
    }

    #[test]
    fn lbfgs_with_backtracking_solves_rosenbrock() {
        let mut x = vec![-1.2, 1.0];
        let mut lbfgs = Lbfgs::new(5);
        let (mut f, mut g) = rosenbrock(&x);
        for _ in 0..100 {
            if dot(&g, &g) < 1e-20 {
                break;
            }
            let d = lbfgs.direction(&g);
            let at = |step: f64| x.iter().zip(&d).map(|(xi, di)| xi + step * di).collect::<Vec<f64>>();
            let found = wolfe_line_search(f, &g, &d, 40, |step| Some(rosenbrock(&at(step)))).unwrap();
            let trial = at(found.step);
            let s = trial.iter().zip(&x).map(|(a, b)| a - b).collect();
            let y = found.gradient.iter().zip(&g).map(|(a, b)| a - b).collect();
            lbfgs.push(s, y);
            (x, f, g) = (trial, found.value, found.gradient);
        }
        assert!((x[0] - 1.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6, "{x:?}");
    }
}
