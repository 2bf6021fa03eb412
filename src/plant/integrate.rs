//! One sample of a simulated plant: zero-order-hold input, classical Runge-Kutta substeps,
//! parameters evaluated at every stage's own time, and no step across a drift's breakpoint.
//! Shared by every simulated plant; each brings its own right-hand side and substep count.

/// The outputs y_0 … y_{T-1} of a sampled plant started at `x0` at t = 0 and driven by
/// `inputs`: y_k = `output`(x(t_k)), read before u_k acts; `step(x, u_k, k)` is the state a
/// sample later, taken only between samples (none after the last).
pub fn run_sampled<X: Copy, U, Y>(
    x0: &X,
    inputs: &[U],
    output: impl Fn(&X) -> Y,
    step: impl Fn(&X, &U, usize) -> X,
) -> Vec<Y> {
    let mut outputs = Vec::with_capacity(inputs.len());
    let mut x = *x0;
    for (k, u) in inputs.iter().enumerate() {
        outputs.push(output(&x));
        if k + 1 < inputs.len() {
            x = step(&x, u, k);
        }
    }
    outputs
}

/// State at t_k + τ from `x` at t_k. `f(t, inside, x)` is dx/dt at time `t` for the
/// integration piece that contains `inside` (a step in a parameter is judged at `inside`, so a
/// stage evaluated exactly at a jump still sees its own side). A sample is cut at every
/// breakpoint strictly inside it; each piece takes about `substeps_per_sample` substeps in
/// proportion to its length (at least one).
pub fn integrate_sample<const N: usize>(
    x: &[f64; N],
    t_k: f64,
    tau: f64,
    substeps_per_sample: usize,
    breakpoints: &[f64],
    f: impl Fn(f64, f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let t_end = t_k + tau;
    let mut x = *x;
    let mut t = t_k;
    let cuts = breakpoints.iter().copied().filter(|&b| b > t_k && b < t_end).chain([t_end]);
    for piece_end in cuts {
        // The small slack keeps 0.05 / 0.01 = 5.000000000000001 at five substeps.
        let substeps = (piece_end - t) / (tau / substeps_per_sample as f64);
        let n = (substeps - 1e-9).ceil().max(1.0) as usize;
        let h = (piece_end - t) / n as f64;
        let (t0, inside) = (t, 0.5 * (t + piece_end));
        for i in 0..n {
            x = rk4_step(&x, t0 + i as f64 * h, h, |t, x| f(t, inside, x));
        }
        t = piece_end;
    }
    x
}

/// One classical RK4 step of length `h` from `(t, x)`.
pub fn rk4_step<const N: usize>(
    x: &[f64; N],
    t: f64,
    h: f64,
    f: impl Fn(f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let k1 = f(t, x);
    let k2 = f(t + h / 2.0, &axpy(x, h / 2.0, &k1));
    let k3 = f(t + h / 2.0, &axpy(x, h / 2.0, &k2));
    let k4 = f(t + h, &axpy(x, h, &k3));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

fn axpy<const N: usize>(x: &[f64; N], a: f64, d: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| x[i] + a * d[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exponential_decay_is_integrated_to_rk4_accuracy_across_a_breakpoint() {
        // dx/dt = -x: x(1) = e^-1; a breakpoint at 0.3 only splits the sample.
        let f = |_: f64, _: f64, x: &[f64; 1]| [-x[0]];
        let whole = integrate_sample(&[1.0], 0.0, 1.0, 10, &[], f);
        let split = integrate_sample(&[1.0], 0.0, 1.0, 10, &[0.3], f);
        for x in [whole, split] {
            assert!((x[0] - (-1.0f64).exp()).abs() < 1e-6, "{x:?}");
        }
    }

    #[test]
    fn a_jump_is_seen_on_its_own_side_of_the_cut() {
        // dx/dt = 0 before t = 0.5, 1 after: x(1) = 0.5 exactly.
        let f = |_: f64, inside: f64, _: &[f64; 1]| [if inside >= 0.5 { 1.0 } else { 0.0 }];
        let x = integrate_sample(&[0.0], 0.0, 1.0, 4, &[0.5], f);
        assert!((x[0] - 0.5).abs() < 1e-15, "{x:?}");
    }
}
