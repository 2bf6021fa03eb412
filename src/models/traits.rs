//! The interface every recurrent plant model implements, and its result types.
//!
//! The paper (eq. 1) writes every family as `x_{k+1} = f(x_k, u_k; Θ)`,
//! `y_k = g(x_k, u_k; Θ)`. Training, the moving-horizon estimator and the
//! stability checks only ever need that form plus exact derivatives, so the
//! trait exposes exactly that: one step, one readout, the step Jacobians, a
//! backpropagation-through-time loss gradient, and the window Jacobian of all
//! outputs with respect to Θ and the initial state.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::backprop::{self, Checked, Fit};
use super::equations::StepAdjoint;
use super::error::{check_finite, check_finite_len, check_len, ModelError};
use super::linalg::with_scratch;

/// The recurrent model families of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    /// Long short-term memory network, state `[c; h]`.
    Lstm,
    /// Gated recurrent unit network (Bonassi, Farina, Scattolini 2021 form).
    Gru,
    /// Neural NARX: feed-forward network on a shift register of past data.
    Nnarx,
    /// Echo state network: fixed random reservoir, trained linear readout.
    Esn,
}

impl Family {
    /// Lowercase name, as used in serialized models.
    pub fn name(self) -> &'static str {
        match self {
            Family::Lstm => "lstm",
            Family::Gru => "gru",
            Family::Nnarx => "nnarx",
            Family::Esn => "esn",
        }
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Result of an open-loop simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// Predicted outputs `ŷ_0 … ŷ_{T-1}`, row-major, length `T * n_outputs`.
    pub outputs: Vec<f64>,
    /// State `x_T` after the last input, to continue the simulation later.
    pub final_state: Vec<f64>,
}

/// One recorded sequence: initial state, inputs and measured outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceData<'a> {
    /// Initial state `x_0`, length `n_states`.
    pub x0: &'a [f64],
    /// Inputs, row-major, length `T * n_inputs`.
    pub inputs: &'a [f64],
    /// Measured outputs, row-major, length `T * n_outputs`.
    pub targets: &'a [f64],
}

/// Linearisation of one step around `(x, u)`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateJacobians {
    /// `∂f/∂x`, `n_states x n_states`.
    pub a: DMatrix<f64>,
    /// `∂f/∂u`, `n_states x n_inputs`.
    pub b: DMatrix<f64>,
    /// `∂g/∂x`, `n_outputs x n_states`.
    pub c: DMatrix<f64>,
}

/// Outputs of a window and their sensitivities, for Gauss-Newton solvers.
///
/// Row `k * n_outputs + j` refers to output `j` at sample `k`.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowJacobian {
    /// Predicted outputs, row-major, length `T * n_outputs`.
    pub outputs: Vec<f64>,
    /// `∂ŷ/∂Θ`, `(T * n_outputs) x n_params`.
    pub d_theta: DMatrix<f64>,
    /// `∂ŷ/∂x_0`, `(T * n_outputs) x n_states`.
    pub d_x0: DMatrix<f64>,
}

impl WindowJacobian {
    /// An empty value whose storage is grown on first use by
    /// [`RecurrentModel::window_jacobian_in`].
    pub fn empty() -> Self {
        Self { outputs: Vec::new(), d_theta: DMatrix::zeros(0, 0), d_x0: DMatrix::zeros(0, 0) }
    }
}

impl Default for WindowJacobian {
    fn default() -> Self {
        Self::empty()
    }
}

/// Reusable buffers for the forward and backward passes.
///
/// Holding one per thread avoids reallocating the stored trajectory on every
/// call; a workspace can be shared between models of any size or family, it is
/// resized as needed.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    pub(crate) states: Vec<f64>,
    pub(crate) outputs: Vec<f64>,
    pub(crate) cache: Vec<f64>,
    pub(crate) lam: Vec<f64>,
    pub(crate) lam_next: Vec<f64>,
    pub(crate) dy: Vec<f64>,
    pub(crate) scratch: Vec<f64>,
    pub(crate) rows: Vec<f64>,
    pub(crate) batch: super::backprop::BatchBuffers,
}

impl Workspace {
    /// Empty workspace; buffers grow on first use.
    pub fn new() -> Self {
        Self::default()
    }
}

/// A discrete-time recurrent model `x⁺ = f(x, u; Θ)`, `y = g(x, u; Θ)`.
///
/// All signals are normalised (inputs in `[-1, 1]`). Sequences are flat
/// row-major slices: sample `k` of an input sequence is
/// `inputs[k * n_inputs..(k + 1) * n_inputs]`. The output `y_k` is the
/// measurement taken before `u_k` acts, so every family here reads out from the
/// state alone; `u` stays in the signatures for generality.
///
/// Every method is provided: a family of this crate writes its equations (the
/// crate-internal `Equations` and `StepAdjoint` traits) and gets this trait
/// from them, and [`AnyModel`](super::AnyModel) hands out the family inside.
pub trait RecurrentModel: Send + Sync {
    /// The family's equations and their adjoint, which every other method
    /// is built on.
    #[doc(hidden)]
    fn equations(&self) -> &dyn StepAdjoint;
    /// Mutable form of [`equations`](Self::equations), for replacing Θ.
    #[doc(hidden)]
    fn equations_mut(&mut self) -> &mut dyn StepAdjoint;

    /// Which family this is.
    fn family(&self) -> Family {
        self.equations().base().family
    }
    /// Number of inputs `n_u`.
    fn n_inputs(&self) -> usize {
        self.equations().base().n_inputs
    }
    /// Number of outputs `n_y`.
    fn n_outputs(&self) -> usize {
        self.equations().base().n_outputs
    }
    /// Number of states `n_x`.
    fn n_states(&self) -> usize {
        self.equations().base().n_states
    }
    /// Number of trainable parameters, the length of [`params`](Self::params).
    fn n_params(&self) -> usize {
        self.params().len()
    }
    /// The trainable parameters Θ in the family's documented layout.
    fn params(&self) -> &[f64] {
        &self.equations().base().theta
    }
    /// Replaces Θ.
    ///
    /// # Errors
    /// [`ModelError::DimensionMismatch`] for a wrong length,
    /// [`ModelError::NonFinite`] for NaN or infinite entries; the model is
    /// left unchanged in both cases.
    fn set_params(&mut self, theta: &[f64]) -> Result<(), ModelError> {
        self.equations_mut().base_mut().set_params(theta)
    }
    /// Default initial state (zeros for every family here).
    fn initial_state(&self) -> Vec<f64> {
        vec![0.0; self.n_states()]
    }
    /// State update `x_next = f(x, u)`.
    ///
    /// # Panics
    /// If a slice is shorter than the model's dimensions (this is the hot path,
    /// the sequence-level methods validate their arguments instead).
    fn step(&self, x: &[f64], u: &[f64], x_next: &mut [f64]) {
        let equations = self.equations();
        match equations.cache_len() {
            0 => equations.step_cached(x, u, x_next, &mut []),
            n => with_scratch(n, |cache| equations.step_cached(x, u, x_next, cache)),
        }
    }
    /// Readout `y = g(x, u)`.
    ///
    /// # Panics
    /// If a slice is shorter than the model's dimensions.
    fn output(&self, x: &[f64], _u: &[f64], y: &mut [f64]) {
        self.equations().readout(x, y);
    }

    /// Open-loop simulation from `x0`: `y_k = g(x_k, u_k)`, then
    /// `x_{k+1} = f(x_k, u_k)`, for `k = 0 … T-1`.
    ///
    /// # Errors
    /// [`ModelError`] if `x0` or `inputs` have the wrong length or are not finite.
    fn simulate(&self, x0: &[f64], inputs: &[f64]) -> Result<Simulation, ModelError> {
        let seq = Checked::new(self, x0, inputs)?;
        Ok(backprop::simulate(self.equations(), seq))
    }

    /// Step Jacobians `∂f/∂x`, `∂f/∂u`, `∂g/∂x` at `(x, u)`.
    ///
    /// # Errors
    /// [`ModelError`] on wrong lengths or non-finite values.
    fn state_jacobians(&self, x: &[f64], u: &[f64]) -> Result<StateJacobians, ModelError> {
        check_finite_len("state", x, self.n_states())?;
        check_finite_len("input", u, self.n_inputs())?;
        Ok(self.equations().step_jacobians(x, u))
    }

    /// Mean squared simulation error over samples `k ≥ washout` and all
    /// outputs, `Σ (ŷ_k − y_k)² / ((T − washout) · n_y)`, and its gradient with
    /// respect to Θ by backpropagation through time, written into `grad`
    /// (overwritten, length `n_params`).
    ///
    /// # Errors
    /// [`ModelError`] on wrong lengths, non-finite data, or `washout ≥ T`.
    fn loss_and_gradient_in(
        &self,
        workspace: &mut Workspace,
        x0: &[f64],
        inputs: &[f64],
        targets: &[f64],
        washout: usize,
        grad: &mut [f64],
    ) -> Result<f64, ModelError> {
        let fit = Fit::new(self, SequenceData { x0, inputs, targets }, washout, grad.len())?;
        Ok(self.equations().loss_and_gradient_sweep(workspace, &fit, grad))
    }

    /// Allocating form of [`loss_and_gradient_in`](Self::loss_and_gradient_in).
    ///
    /// # Errors
    /// As [`loss_and_gradient_in`](Self::loss_and_gradient_in).
    fn loss_and_gradient(
        &self,
        x0: &[f64],
        inputs: &[f64],
        targets: &[f64],
        washout: usize,
    ) -> Result<(f64, Vec<f64>), ModelError> {
        let mut grad = vec![0.0; self.n_params()];
        let loss =
            self.loss_and_gradient_in(&mut Workspace::new(), x0, inputs, targets, washout, &mut grad)?;
        Ok((loss, grad))
    }

    /// Outputs of the window simulated from `x0` and their Jacobians with
    /// respect to Θ and `x0`, written into `jacobian` (resized as needed, so a
    /// value kept between calls does not reallocate).
    ///
    /// # Errors
    /// [`ModelError`] on wrong lengths or non-finite data.
    fn window_jacobian_in(
        &self,
        workspace: &mut Workspace,
        x0: &[f64],
        inputs: &[f64],
        jacobian: &mut WindowJacobian,
    ) -> Result<(), ModelError> {
        let seq = Checked::new(self, x0, inputs)?;
        self.equations().window_jacobian_sweep(workspace, seq, jacobian);
        Ok(())
    }

    /// Allocating form of [`window_jacobian_in`](Self::window_jacobian_in).
    ///
    /// # Errors
    /// As [`window_jacobian_in`](Self::window_jacobian_in).
    fn window_jacobian(&self, x0: &[f64], inputs: &[f64]) -> Result<WindowJacobian, ModelError> {
        let mut jacobian = WindowJacobian::empty();
        self.window_jacobian_in(&mut Workspace::new(), x0, inputs, &mut jacobian)?;
        Ok(jacobian)
    }

    /// Residual of the family's sufficient δISS (or echo-state) condition:
    /// negative means the condition holds. `None` if the family has none.
    fn stability_residual(&self) -> Option<f64> {
        self.equations().stability()
    }

    /// Gradient of [`stability_residual`](Self::stability_residual) with respect to Θ, where
    /// the family has it in closed form; `None` otherwise (callers then difference it).
    fn stability_residual_gradient(&self) -> Option<Vec<f64>> {
        self.equations().stability_gradient()
    }
}

/// A family is its equations: everything else of the interface is shared.
impl<M: StepAdjoint> RecurrentModel for M {
    fn equations(&self) -> &dyn StepAdjoint {
        self
    }
    fn equations_mut(&mut self) -> &mut dyn StepAdjoint {
        self
    }
}

/// Checks `x0` and `inputs` against the model and returns the number of samples.
pub(crate) fn validate_sequence<M: RecurrentModel + ?Sized>(
    model: &M,
    x0: &[f64],
    inputs: &[f64],
) -> Result<usize, ModelError> {
    check_finite_len("initial state", x0, model.n_states())?;
    let nu = model.n_inputs();
    let samples = inputs.len().checked_div(nu).unwrap_or(0);
    check_len("inputs", inputs.len(), samples * nu)?;
    if samples == 0 {
        return Err(ModelError::SequenceTooShort { samples: 0, washout: 0 });
    }
    check_finite("inputs", inputs)?;
    Ok(samples)
}

/// Checks the targets and washout of a loss evaluation.
pub(crate) fn validate_targets(
    n_outputs: usize,
    samples: usize,
    targets: &[f64],
    washout: usize,
) -> Result<(), ModelError> {
    check_finite_len("targets", targets, samples * n_outputs)?;
    if washout >= samples {
        return Err(ModelError::SequenceTooShort { samples, washout });
    }
    Ok(())
}
