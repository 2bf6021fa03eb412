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

use super::equations::{Adjoints, StepAdjoint, StepData};
use super::error::check_len;
use super::traits::{
    validate_sequence, validate_targets, RecurrentModel, SequenceData, Simulation, WindowJacobian, Workspace,
};
use super::ModelError;

/// A sequence checked against the model: `samples` inputs to apply from `x0`.
#[derive(Debug, Clone, Copy)]
pub struct Checked<'a> {
    /// Initial state, `n_states` finite values.
    pub x0: &'a [f64],
    /// Inputs, `samples * n_inputs` finite values.
    pub inputs: &'a [f64],
    /// Number of samples, at least one.
    pub samples: usize,
}

impl<'a> Checked<'a> {
    /// Checks `x0` and `inputs` against `model`.
    ///
    /// # Errors
    /// [`ModelError`] on wrong lengths, non-finite values or no samples.
    pub(crate) fn new<M: RecurrentModel + ?Sized>(
        model: &M,
        x0: &'a [f64],
        inputs: &'a [f64],
    ) -> Result<Self, ModelError> {
        let samples = validate_sequence(model, x0, inputs)?;
        Ok(Self { x0, inputs, samples })
    }
}

/// The data of a loss evaluation, checked against the model.
#[derive(Debug, Clone, Copy)]
pub struct Fit<'a> {
    /// The simulated sequence.
    pub seq: Checked<'a>,
    /// Measured outputs, `samples * n_outputs` finite values.
    pub targets: &'a [f64],
    /// Leading samples left out of the loss, fewer than `samples`.
    pub washout: usize,
}

impl<'a> Fit<'a> {
    /// Checks a loss evaluation's data, and the length of its gradient,
    /// against `model`.
    ///
    /// # Errors
    /// [`ModelError`] on wrong lengths, non-finite data, or `washout ≥ T`.
    pub(crate) fn new<M: RecurrentModel + ?Sized>(
        model: &M,
        seq: SequenceData<'a>,
        washout: usize,
        grad_len: usize,
    ) -> Result<Self, ModelError> {
        check_len("gradient", grad_len, model.n_params())?;
        let seq_checked = Checked::new(model, seq.x0, seq.inputs)?;
        validate_targets(model.n_outputs(), seq_checked.samples, seq.targets, washout)?;
        Ok(Self { seq: seq_checked, targets: seq.targets, washout })
    }
}

/// Simulation through the cached step, so families whose step and readout
/// share work (NNARX) compute it once.
pub(crate) fn simulate<M: StepAdjoint + ?Sized>(model: &M, seq: Checked<'_>) -> Simulation {
    let base = model.base();
    let (nu, ny) = (base.n_inputs, base.n_outputs);
    let mut outputs = vec![0.0; seq.samples * ny];
    let mut cache = vec![0.0; model.cache_len()];
    let mut x = seq.x0.to_vec();
    let mut x_next = vec![0.0; x.len()];
    for (u, y) in seq.inputs.chunks_exact(nu).zip(outputs.chunks_exact_mut(ny)) {
        model.forward_cached(&x, u, &mut x_next, y, &mut cache);
        std::mem::swap(&mut x, &mut x_next);
    }
    Simulation { outputs, final_state: x }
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

/// Runs and stores the forward pass of a checked sequence in the workspace.
pub(crate) fn forward_pass<M: StepAdjoint + ?Sized>(model: &M, ws: &mut Workspace, seq: Checked<'_>) {
    let base = model.base();
    let (nx, nu, ny, nc) = (base.n_states, base.n_inputs, base.n_outputs, model.cache_len());
    let Checked { x0, inputs, samples } = seq;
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

/// Loss and gradient by backpropagation through time, one step at a time.
pub(crate) fn loss_and_gradient<M: StepAdjoint + ?Sized>(
    model: &M,
    ws: &mut Workspace,
    fit: &Fit<'_>,
    grad: &mut [f64],
) -> f64 {
    let Fit { seq, targets, washout } = *fit;
    let (inputs, samples) = (seq.inputs, seq.samples);
    let base = model.base();
    let ny = base.n_outputs;
    forward_pass(model, ws, seq);
    let dims = (base.n_states, base.n_inputs, model.cache_len());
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
        let adjoints = Adjoints {
            lam_next: if need_lam && k + 1 < samples { Some(&lam_next[..]) } else { None },
            dy: dy_k,
            lam: if need_lam { Some(&mut lam[..]) } else { None },
        };
        model.backward_step(step_data(states, inputs, cache, k, dims), adjoints, grad, scratch);
        std::mem::swap(lam, lam_next);
    }
    loss
}

/// Window outputs and Jacobians, one reverse sweep per output row.
pub(crate) fn window_jacobian<M: StepAdjoint + ?Sized>(
    model: &M,
    ws: &mut Workspace,
    seq: Checked<'_>,
    jac: &mut WindowJacobian,
) {
    forward_pass(model, ws, seq);
    let (inputs, samples) = (seq.inputs, seq.samples);
    let base = model.base();
    let (nx, ny, np) = (base.n_states, base.n_outputs, base.theta.len());
    let dims = (nx, base.n_inputs, model.cache_len());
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
            let first = Adjoints { lam_next: None, dy: Some(&dy[..]), lam: Some(&mut lam[..]) };
            model.backward_step(step_data(states, inputs, cache, k, dims), first, grad, scratch);
            dy[j] = 0.0;
            for kk in (0..k).rev() {
                std::mem::swap(lam, lam_next);
                let earlier = Adjoints { lam_next: Some(&lam_next[..]), dy: None, lam: Some(&mut lam[..]) };
                model.backward_step(step_data(states, inputs, cache, kk, dims), earlier, grad, scratch);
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
}
