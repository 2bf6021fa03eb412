//! What a family writes: its step, its readout and their derivatives.
//!
//! Every [`RecurrentModel`](super::RecurrentModel) method comes from these two
//! traits (see `traits`): the sizes and Θ from [`ModelBase`], the open-loop
//! simulation, the loss gradient and the window Jacobian from the sweeps in
//! `backprop` over [`StepAdjoint::backward_step`]. A family is thus its
//! equations: [`Equations`] for one step forward, [`StepAdjoint`] for the
//! same step backward.
//!
//! The traits are public only so that `RecurrentModel` can hand them out as
//! trait objects (which lets [`AnyModel`](super::AnyModel) dispatch once);
//! they live in a private module and are not part of the crate's interface.

use super::backprop::{self, Checked, Fit};
use super::base::ModelBase;
use super::traits::{StateJacobians, WindowJacobian, Workspace};

/// One step of a family: `x⁺ = f(x, u)`, `y = g(x)`.
pub trait Equations: Send + Sync {
    /// The sizes and Θ.
    fn base(&self) -> &ModelBase;
    /// The sizes and Θ, for replacing Θ.
    fn base_mut(&mut self) -> &mut ModelBase;
    /// Values kept per step by [`step_cached`](Self::step_cached) for the
    /// backward step (gate activations); none by default.
    fn cache_len(&self) -> usize {
        0
    }
    /// Readout `y = g(x)`; the output is measured before the input acts.
    fn readout(&self, x: &[f64], y: &mut [f64]);
    /// State update `x_next = f(x, u)`, storing what the backward step needs
    /// in `cache` (`cache_len` values).
    fn step_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], cache: &mut [f64]);
    /// `y = g(x)` and `x_next = f(x, u)` with the cache. Families whose step
    /// computes the readout anyway (NNARX) do both at once.
    fn forward_cached(&self, x: &[f64], u: &[f64], x_next: &mut [f64], y: &mut [f64], cache: &mut [f64]) {
        self.readout(x, y);
        self.step_cached(x, u, x_next, cache);
    }
    /// `∂f/∂x`, `∂f/∂u`, `∂g/∂x` at `(x, u)`, whose lengths and finiteness
    /// are already checked.
    fn step_jacobians(&self, x: &[f64], u: &[f64]) -> StateJacobians;
    /// Residual of the family's sufficient δISS (or echo-state) condition,
    /// negative when it holds; `None` if the family has none.
    fn stability(&self) -> Option<f64>;
    /// Gradient of [`stability`](Self::stability) with respect to Θ where the
    /// family has it in closed form.
    fn stability_gradient(&self) -> Option<Vec<f64>> {
        None
    }
}

/// Borrowed data of one stored step `k`.
pub struct StepData<'a> {
    /// State `x_k`.
    pub x: &'a [f64],
    /// Input `u_k`.
    pub u: &'a [f64],
    /// State `x_{k+1}`.
    pub x_next: &'a [f64],
    /// What [`Equations::step_cached`] stored for this step.
    pub cache: &'a [f64],
}

/// The adjoints through one step of a reverse sweep.
pub struct Adjoints<'a> {
    /// Adjoint of `x_{k+1}`; `None` means zero.
    pub lam_next: Option<&'a [f64]>,
    /// Adjoint of `y_k`; `None` means zero.
    pub dy: Option<&'a [f64]>,
    /// Overwritten with the adjoint of `x_k`, if given.
    pub lam: Option<&'a mut [f64]>,
}

/// The vector-Jacobian product of one step, and the sweeps built on it.
pub trait StepAdjoint: Equations {
    /// Temporary values needed by [`backward_step`](Self::backward_step).
    fn scratch_len(&self) -> usize;
    /// `false` when Θ only enters the readout (ESN), so the loss gradient
    /// needs no state adjoint.
    fn params_affect_dynamics(&self) -> bool {
        true
    }
    /// Given the adjoints of `x_{k+1}` and `y_k`, adds this step's
    /// contribution to `grad` and, if asked, writes the adjoint of `x_k`.
    fn backward_step(&self, step: StepData<'_>, adj: Adjoints<'_>, grad: &mut [f64], scratch: &mut [f64]);
    /// Loss and gradient of a checked sequence, `grad` overwritten; one
    /// backward sweep unless the family batches it.
    fn loss_and_gradient_sweep(&self, ws: &mut Workspace, fit: &Fit<'_>, grad: &mut [f64]) -> f64 {
        backprop::loss_and_gradient(self, ws, fit, grad)
    }
    /// Window outputs and Jacobians of a checked sequence; one reverse sweep
    /// per output row unless the family batches them.
    fn window_jacobian_sweep(&self, ws: &mut Workspace, seq: Checked<'_>, jac: &mut WindowJacobian) {
        backprop::window_jacobian(self, ws, seq, jac);
    }
}
