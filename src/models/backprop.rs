//! Reverse-mode differentiation through a simulated sequence, shared by all
//! families.
//!
//! A family only describes one step: a forward pass that keeps the gate
//! activations it will need again, and the vector-Jacobian product of that
//! step (the adjoint recursion `λ_k = ∂f/∂xᵀ λ_{k+1} + ∂g/∂xᵀ δy_k`, plus the
//! Θ-gradient accumulation `∂f/∂Θᵀ λ_{k+1} + ∂g/∂Θᵀ δy_k`). From that this
//! module builds the loss gradient (one backward sweep, O(T) steps, no dense
//! `∂f/∂Θ` matrices) and the window Jacobian (one backward sweep per output
//! row, reusing a single forward pass). Reverse mode is the right choice for
//! the window Jacobian because `T · n_y` rows are far fewer than the
//! hundreds of parameters.

use nalgebra::DMatrix;

use super::traits::{
    validate_sequence, validate_targets, RecurrentModel, Simulation, WindowJacobian, Workspace,
};
use super::ModelError;

/// Borrowed data of one stored step `k`.
pub(crate) struct StepData<'a> {
    /// State `x_k`.
    pub x: &'a [f64],
    /// Input `u_k`.
    pub u: &'a [f64],
    /// State `x_{k+1}`.
    pub x_next: &'a [f64],
    /// What [`StepAdjoint::forward_cached`] stored for this step.
    pub cache: &'a [f64],
}

/// One-step forward pass with a cache, and its vector-Jacobian product.
pub(crate) trait StepAdjoint: RecurrentModel {
    /// Values kept per step by [`forward_cached`](Self::forward_cached).
    fn cache_len(&self) -> usize;
    /// Temporary values needed by [`backward_step`](Self::backward_step).
    fn scratch_len(&self) -> usize;
    /// `false` when Θ only enters the readout (ESN), so the loss gradient
    /// needs no state adjoint.
    fn params_affect_dynamics(&self) -> bool {
        true
    }
    /// `y = g(x, u)`, `x_next = f(x, u)`, and whatever the backward step needs.
    fn forward_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], y: &mut [f64], cache: &mut [f64]);
    /// Given the adjoint `lam_next` of `x_{k+1}` and `dy` of `y_k` (`None`
    /// meaning zero), adds this step's contribution to `grad` and, if `lam` is
    /// given, overwrites it with the adjoint of `x_k`.
    fn backward_step(
        &self,
        step: StepData<'_>,
        lam_next: Option<&[f64]>,
        dy: Option<&[f64]>,
        lam: Option<&mut [f64]>,
        grad: &mut [f64],
        scratch: &mut [f64],
    );
}

/// Simulation through the cached step, so families whose `step` and `output`
/// share work (NNARX) compute it once.
pub(crate) fn simulate<M: StepAdjoint>(
    model: &M,
    x0: &[f64],
    inputs: &[f64],
) -> Result<Simulation, ModelError> {
    let samples = validate_sequence(model, x0, inputs)?;
    let (nu, ny) = (model.n_inputs(), model.n_outputs());
    let mut outputs = vec![0.0; samples * ny];
    let mut cache = vec![0.0; model.cache_len()];
    let mut x = x0.to_vec();
    let mut x_next = vec![0.0; x.len()];
    for (u, y) in inputs.chunks_exact(nu).zip(outputs.chunks_exact_mut(ny)) {
        model.forward_cached(&x, u, &mut x_next, y, &mut cache);
        std::mem::swap(&mut x, &mut x_next);
    }
    Ok(Simulation { outputs, final_state: x })
}

/// Matrices for families that batch the window Jacobian's reverse sweeps
/// over all output rows (see `lstm_window`).
#[derive(Debug, Clone, Default)]
pub(crate) struct BatchBuffers {
    /// Gate adjoints `δa` of every step (and, for the window, every row).
    pub p: DMatrix<f64>,
    /// Cell-state adjoints of all rows (window Jacobian).
    pub lam_a: DMatrix<f64>,
    /// Hidden-state adjoints of all rows (window Jacobian).
    pub lam_b: DMatrix<f64>,
    /// Stacked recurrent gate weights `[U_f; U_i; U_o; U_c]`.
    pub weights: DMatrix<f64>,
    /// Per-step regressors `[u_k; h_k; 1]` (window Jacobian).
    pub z: DMatrix<f64>,
    /// Gate-weight gradients of all rows before scattering (window Jacobian).
    pub o: DMatrix<f64>,
    /// Stacked input gate weights `[W_f; W_i; W_o; W_c]`.
    pub w_in: DMatrix<f64>,
    /// Input pre-activations `W u_k` of all steps.
    pub pre: DMatrix<f64>,
    /// Output adjoints `δy_k` of all steps.
    pub dy: DMatrix<f64>,
    /// Gradient of the stacked input weights.
    pub g_in: DMatrix<f64>,
    /// Gradient of the stacked recurrent weights.
    pub g_rec: DMatrix<f64>,
    /// Gradient of the readout weights.
    pub g_out: DMatrix<f64>,
}

/// Resizes `m` to `rows x cols` only if its shape differs, so buffers kept in
/// a workspace are reused between calls. Contents are unspecified.
pub(crate) fn ensure_shape(m: &mut DMatrix<f64>, rows: usize, cols: usize) {
    if m.shape() != (rows, cols) {
        *m = DMatrix::zeros(rows, cols);
    }
}

/// Runs and stores the forward pass in the workspace; returns `T`.
pub(crate) fn forward_pass<M: StepAdjoint>(
    model: &M,
    ws: &mut Workspace,
    x0: &[f64],
    inputs: &[f64],
) -> Result<usize, ModelError> {
    let samples = validate_sequence(model, x0, inputs)?;
    let (nx, nu, ny, nc) = (model.n_states(), model.n_inputs(), model.n_outputs(), model.cache_len());
    ws.states.resize((samples + 1) * nx, 0.0);
    ws.outputs.resize(samples * ny, 0.0);
    ws.cache.resize(samples * nc, 0.0);
    ws.lam.resize(nx, 0.0);
    ws.lam_next.resize(nx, 0.0);
    ws.dy.resize(ny, 0.0);
    ws.scratch.resize(model.scratch_len(), 0.0);
    ws.states[..nx].copy_from_slice(x0);
    for k in 0..samples {
        let (done, rest) = ws.states.split_at_mut((k + 1) * nx);
        model.forward_cached(
            &done[k * nx..],
            &inputs[k * nu..(k + 1) * nu],
            &mut rest[..nx],
            &mut ws.outputs[k * ny..(k + 1) * ny],
            &mut ws.cache[k * nc..(k + 1) * nc],
        );
    }
    Ok(samples)
}

fn step_data<'a>(
    states: &'a [f64],
    inputs: &'a [f64],
    cache: &'a [f64],
    k: usize,
    (nx, nu, nc): (usize, usize, usize),
) -> StepData<'a> {
    StepData {
        x: &states[k * nx..(k + 1) * nx],
        u: &inputs[k * nu..(k + 1) * nu],
        x_next: &states[(k + 1) * nx..(k + 2) * nx],
        cache: &cache[k * nc..(k + 1) * nc],
    }
}

/// Loss and gradient by backpropagation through time.
pub(crate) fn loss_and_gradient<M: StepAdjoint>(
    model: &M,
    ws: &mut Workspace,
    x0: &[f64],
    inputs: &[f64],
    targets: &[f64],
    washout: usize,
    grad: &mut [f64],
) -> Result<f64, ModelError> {
    let ny = model.n_outputs();
    super::error::check_len("gradient", grad.len(), model.n_params())?;
    let samples = validate_sequence(model, x0, inputs)?;
    validate_targets(ny, samples, targets, washout)?;
    forward_pass(model, ws, x0, inputs)?;
    let dims = (model.n_states(), model.n_inputs(), model.cache_len());
    let count = ((samples - washout) * ny) as f64;
    let loss = ws.outputs[washout * ny..]
        .iter()
        .zip(&targets[washout * ny..])
        .map(|(p, t)| (p - t) * (p - t))
        .sum::<f64>()
        / count;

    let scale = 2.0 / count;
    grad.fill(0.0);
    let need_lam = model.params_affect_dynamics();
    let Workspace { states, outputs, cache, lam, lam_next, dy, scratch, .. } = ws;
    let first = if need_lam { 0 } else { washout };
    for k in (first..samples).rev() {
        let dy_k = if k >= washout {
            for ((d, p), t) in
                dy.iter_mut().zip(&outputs[k * ny..(k + 1) * ny]).zip(&targets[k * ny..(k + 1) * ny])
            {
                *d = scale * (p - t);
            }
            Some(&dy[..])
        } else {
            None
        };
        let lam_in = if need_lam && k + 1 < samples { Some(&lam_next[..]) } else { None };
        let lam_out = if need_lam { Some(&mut lam[..]) } else { None };
        model.backward_step(step_data(states, inputs, cache, k, dims), lam_in, dy_k, lam_out, grad, scratch);
        std::mem::swap(lam, lam_next);
    }
    Ok(loss)
}

/// Window outputs and Jacobians, one reverse sweep per output row.
pub(crate) fn window_jacobian<M: StepAdjoint>(
    model: &M,
    ws: &mut Workspace,
    x0: &[f64],
    inputs: &[f64],
    jac: &mut WindowJacobian,
) -> Result<(), ModelError> {
    let samples = forward_pass(model, ws, x0, inputs)?;
    let (nx, ny, np) = (model.n_states(), model.n_outputs(), model.n_params());
    let dims = (nx, model.n_inputs(), model.cache_len());
    let rows = samples * ny;
    ensure_shape(&mut jac.d_theta, rows, np);
    ensure_shape(&mut jac.d_x0, rows, nx);
    jac.outputs.clear();
    jac.outputs.extend_from_slice(&ws.outputs);

    let Workspace { states, cache, lam, lam_next, dy, scratch, rows: theta_rows, .. } = ws;
    // Rows are accumulated contiguously (row-major) and transposed into the
    // column-major matrix once at the end.
    theta_rows.clear();
    theta_rows.resize(rows * np, 0.0);
    dy.fill(0.0);
    let d_x0 = jac.d_x0.as_mut_slice();
    for k in 0..samples {
        for j in 0..ny {
            let r = k * ny + j;
            let grad = &mut theta_rows[r * np..(r + 1) * np];
            dy[j] = 1.0;
            model.backward_step(
                step_data(states, inputs, cache, k, dims),
                None,
                Some(&dy[..]),
                Some(&mut lam[..]),
                grad,
                scratch,
            );
            dy[j] = 0.0;
            for kk in (0..k).rev() {
                std::mem::swap(lam, lam_next);
                model.backward_step(
                    step_data(states, inputs, cache, kk, dims),
                    Some(&lam_next[..]),
                    None,
                    Some(&mut lam[..]),
                    grad,
                    scratch,
                );
            }
            for (i, v) in lam.iter().enumerate() {
                d_x0[i * rows + r] = *v;
            }
        }
    }
    let d_theta = jac.d_theta.as_mut_slice();
    for (r, row) in theta_rows.chunks_exact(np).enumerate() {
        for (p, v) in row.iter().enumerate() {
            d_theta[p * rows + r] = *v;
        }
    }
    Ok(())
}
