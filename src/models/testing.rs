//! Finite-difference checks shared by the family tests.
//!
//! Every analytic derivative is compared with central differences; the error
//! is measured relative to the largest entry of the numerical derivative so
//! that tiny entries do not dominate.

use super::init::SplitMix64;
use super::traits::RecurrentModel;

/// Central-difference step; with f64 the truncation and rounding errors of
/// this step are both far below the 1e-6 tolerance.
const H: f64 = 1e-5;
/// Tolerance on the relative error.
pub(crate) const TOL: f64 = 1e-6;

/// Uniform values in `[-scale, scale)`.
pub(crate) fn random_vec(rng: &mut SplitMix64, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.symmetric(scale)).collect()
}

/// `max |a − b| / max |b|`.
pub(crate) fn rel_err(analytic: &[f64], numeric: &[f64]) -> f64 {
    assert_eq!(analytic.len(), numeric.len());
    let diff = analytic.iter().zip(numeric).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let scale = numeric.iter().map(|b| b.abs()).fold(0.0, f64::max);
    diff / scale.max(1e-10)
}

/// Central differences of `f: R^n -> R^m` at `p`; returns row-major `m x n`.
fn numeric_jacobian(p: &[f64], m: usize, mut f: impl FnMut(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let n = p.len();
    let mut out = vec![0.0; m * n];
    let mut q = p.to_vec();
    for j in 0..n {
        q[j] = p[j] + H;
        let plus = f(&q);
        q[j] = p[j] - H;
        let minus = f(&q);
        q[j] = p[j];
        for i in 0..m {
            out[i * n + j] = (plus[i] - minus[i]) / (2.0 * H);
        }
    }
    out
}

fn row_major(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

/// Checks `∂f/∂x`, `∂f/∂u`, `∂g/∂x` at `(x, u)`.
pub(crate) fn check_state_jacobians<M: RecurrentModel>(model: &M, x: &[f64], u: &[f64]) {
    let (nx, ny) = (model.n_states(), model.n_outputs());
    let jac = model.state_jacobians(x, u).expect("state jacobians");
    let step_x = |xp: &[f64]| {
        let mut out = vec![0.0; nx];
        model.step(xp, u, &mut out);
        out
    };
    let step_u = |up: &[f64]| {
        let mut out = vec![0.0; nx];
        model.step(x, up, &mut out);
        out
    };
    let out_x = |xp: &[f64]| {
        let mut out = vec![0.0; ny];
        model.output(xp, u, &mut out);
        out
    };
    let ea = rel_err(&row_major(&jac.a), &numeric_jacobian(x, nx, step_x));
    let eb = rel_err(&row_major(&jac.b), &numeric_jacobian(u, nx, step_u));
    let ec = rel_err(&row_major(&jac.c), &numeric_jacobian(x, ny, out_x));
    assert!(ea < TOL, "{:?} A rel err {ea}", model.family());
    assert!(eb < TOL, "{:?} B rel err {eb}", model.family());
    assert!(ec < TOL, "{:?} C rel err {ec}", model.family());
}

/// Checks the BPTT gradient against differences of the loss.
pub(crate) fn check_loss_gradient<M: RecurrentModel + Clone>(
    model: &M,
    x0: &[f64],
    inputs: &[f64],
    targets: &[f64],
    washout: usize,
) {
    let (loss, grad) = model.loss_and_gradient(x0, inputs, targets, washout).expect("loss and gradient");
    let sim = model.simulate(x0, inputs).expect("simulate");
    let ny = model.n_outputs();
    let direct: f64 = sim.outputs[washout * ny..]
        .iter()
        .zip(&targets[washout * ny..])
        .map(|(p, t)| (p - t) * (p - t))
        .sum::<f64>()
        / (sim.outputs.len() - washout * ny) as f64;
    assert!((loss - direct).abs() <= 1e-12 * direct.max(1.0));
    let mut probe = model.clone();
    let numeric = numeric_jacobian(model.params(), 1, |theta| {
        probe.set_params(theta).expect("set params");
        vec![probe.loss_and_gradient(x0, inputs, targets, washout).expect("loss").0]
    });
    let e = rel_err(&grad, &numeric);
    assert!(e < TOL, "{:?} loss gradient rel err {e}", model.family());
}

/// Checks the window Jacobian with respect to Θ and `x0`.
pub(crate) fn check_window_jacobian<M: RecurrentModel + Clone>(model: &M, x0: &[f64], inputs: &[f64]) {
    let jac = model.window_jacobian(x0, inputs).expect("window jacobian");
    let sim = model.simulate(x0, inputs).expect("simulate");
    assert_eq!(jac.outputs, sim.outputs);
    let rows = sim.outputs.len();
    let mut probe = model.clone();
    let numeric_theta = numeric_jacobian(model.params(), rows, |theta| {
        probe.set_params(theta).expect("set params");
        probe.simulate(x0, inputs).expect("simulate").outputs
    });
    let numeric_x0 = numeric_jacobian(x0, rows, |xp| model.simulate(xp, inputs).expect("simulate").outputs);
    let et = rel_err(&row_major(&jac.d_theta), &numeric_theta);
    let ex = rel_err(&row_major(&jac.d_x0), &numeric_x0);
    assert!(et < TOL, "{:?} d_theta rel err {et}", model.family());
    assert!(ex < TOL, "{:?} d_x0 rel err {ex}", model.family());
}

/// Runs every derivative check on one model with random data.
pub(crate) fn check_all_derivatives<M: RecurrentModel + Clone>(model: &M, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let (nx, nu, ny) = (model.n_states(), model.n_inputs(), model.n_outputs());
    let x = random_vec(&mut rng, nx, 0.8);
    let u = random_vec(&mut rng, nu, 1.0);
    check_state_jacobians(model, &x, &u);
    let samples = 12;
    let inputs = random_vec(&mut rng, samples * nu, 1.0);
    let targets = random_vec(&mut rng, samples * ny, 1.0);
    check_loss_gradient(model, &x, &inputs, &targets, 3);
    check_loss_gradient(model, &x, &inputs, &targets, 0);
    check_window_jacobian(model, &x, &inputs[..7 * nu]);
}
