//! The LSTM observer of Terzi et al. 2021: the output error corrects the three sigmoid gates.
//!
//! With e = y − ŷ, ŷ = U_y ĥ + b_y:
//! ĉ⁺ = σ(W_f u + U_f ĥ + b_f + L_f e)∘ĉ + σ(W_i u + U_i ĥ + b_i + L_i e)∘tanh(W_c u + U_c ĥ + b_c),
//! ĥ⁺ = σ(W_o u + U_o ĥ + b_o + L_o e)∘tanh(ĉ⁺).
//! The candidate is not corrected. Whatever the measurement, the gates stay in (0, 1), so the
//! estimate stays in the model's invariant set and cannot blow up. Gains: see `lstm_gain`.
//! [`name`](StateEstimator::name) is `lstm_gates` for bound-designed or fixed gains and
//! `lstm_gates_kf` for Kalman-matched ones.

use super::lstm_gain::{
    dot, sigmoid, LstmGainDesign, LstmGainMethod, LstmGains, LstmView, ObserverBound, C, F, I, O,
};
use super::{all_finite, ObserverError, StateEstimator};
use crate::models::RecurrentModel;

/// The gate observer; see the module documentation.
#[derive(Debug, Clone)]
pub struct LstmGateObserver {
    gains: LstmGains,
    bound: ObserverBound,
    /// `Some` if the gains were designed, and are redesigned after a weight update.
    design: Option<LstmGainDesign>,
    state: Vec<f64>,
    next: Vec<f64>,
    /// Output error, then the four gate pre-activations.
    scratch: Vec<f64>,
}

impl LstmGateObserver {
    /// An observer at the model's initial state with gains designed by `design`.
    ///
    /// # Errors
    /// [`ObserverError`] if the model is not an LSTM or the design settings are invalid.
    pub fn new(model: &dyn RecurrentModel, design: &LstmGainDesign) -> Result<Self, ObserverError> {
        design.validate()?;
        let (gains, bound) = design.design(model, None, design.evaluations)?;
        Ok(Self::build(model, gains, bound, Some(design.clone())))
    }

    /// An observer with fixed gains (kept after weight updates; only the bound is recomputed).
    ///
    /// # Errors
    /// [`ObserverError`] if the model is not an LSTM or the gains do not fit it.
    pub fn with_gains(model: &dyn RecurrentModel, gains: LstmGains) -> Result<Self, ObserverError> {
        let bound = super::observer_bound(model, &gains)?;
        Ok(Self::build(model, gains, bound, None))
    }

    fn build(
        model: &dyn RecurrentModel,
        gains: LstmGains,
        bound: ObserverBound,
        design: Option<LstmGainDesign>,
    ) -> Self {
        let mut observer =
            Self { gains, bound, design, state: Vec::new(), next: Vec::new(), scratch: Vec::new() };
        observer.reset(model);
        observer
    }

    /// The gains in use.
    pub fn gains(&self) -> &LstmGains {
        &self.gains
    }

    /// The convergence bound of the gains in use on the current weights.
    pub fn bound(&self) -> &ObserverBound {
        &self.bound
    }
}

/// One observer step from `x` into `x_next`; `scratch` holds at least `ny + 4 nh` values.
fn observer_step(
    view: &LstmView<'_>,
    gains: &LstmGains,
    x: &[f64],
    u: &[f64],
    y: &[f64],
    x_next: &mut [f64],
    scratch: &mut [f64],
) {
    let (nu, nh, ny) = (view.nu, view.nh, view.ny);
    let (c, h) = x[..2 * nh].split_at(nh);
    let (e, pre) = scratch[..ny + 4 * nh].split_at_mut(ny);
    let measured = all_finite(&y[..ny]);
    let uy = view.uy();
    for (j, ej) in e.iter_mut().enumerate() {
        let y_hat = view.by()[j] + dot(&uy[j * nh..(j + 1) * nh], h);
        *ej = if measured { y[j] - y_hat } else { 0.0 };
    }
    for g in [F, I, O, C] {
        let (w, r, b) = (view.w(g), view.u(g), view.b(g));
        for i in 0..nh {
            let mut a = b[i] + dot(&w[i * nu..(i + 1) * nu], &u[..nu]) + dot(&r[i * nh..(i + 1) * nh], h);
            if g != C {
                a += dot(&gains.gate(g)[i * ny..(i + 1) * ny], e);
            }
            pre[g * nh + i] = a;
        }
    }
    let (x_c, x_h) = x_next[..2 * nh].split_at_mut(nh);
    for i in 0..nh {
        let f = sigmoid(pre[F * nh + i]);
        let ig = sigmoid(pre[I * nh + i]);
        let o = sigmoid(pre[O * nh + i]);
        let candidate = pre[C * nh + i].tanh();
        let cn = f * c[i] + ig * candidate;
        x_c[i] = cn;
        x_h[i] = o * cn.tanh();
    }
}

impl StateEstimator for LstmGateObserver {
    fn name(&self) -> &'static str {
        match self.design.as_ref().map(|d| d.method) {
            Some(LstmGainMethod::MatchKalman) => "lstm_gates_kf",
            _ => "lstm_gates",
        }
    }

    fn reset(&mut self, model: &dyn RecurrentModel) {
        self.state = model.initial_state();
        self.next = vec![0.0; self.state.len()];
        let nh = self.state.len() / 2;
        self.scratch = vec![0.0; model.n_outputs() + 4 * nh];
    }

    fn update(&mut self, model: &dyn RecurrentModel, u: &[f64], y_measured: &[f64]) {
        match LstmView::of(model, "lstm_gates") {
            Ok(view) if self.gains.fits(&view) && self.scratch.len() >= view.ny + 4 * view.nh => {
                observer_step(
                    &view,
                    &self.gains,
                    &self.state,
                    u,
                    y_measured,
                    &mut self.next,
                    &mut self.scratch,
                );
            }
            // Not the LSTM the observer was built for: predict only.
            _ => model.step(&self.state, u, &mut self.next),
        }
        std::mem::swap(&mut self.state, &mut self.next);
    }

    fn state(&self) -> &[f64] {
        &self.state
    }

    fn set_state(&mut self, x: &[f64]) {
        self.state.copy_from_slice(x);
    }

    fn weights_changed(&mut self, model: &dyn RecurrentModel) {
        let redesigned = self
            .design
            .as_ref()
            .and_then(|design| design.design(model, Some(&self.gains), design.redesign_evaluations).ok());
        if let Some((gains, bound)) = redesigned {
            self.gains = gains;
            self.bound = bound;
        } else if let Ok(bound) = super::observer_bound(model, &self.gains) {
            self.bound = bound;
        }
    }
}
