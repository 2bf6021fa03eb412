//! The validation gate: an update is put in force only if it predicts the recent windows that
//! its own solve did not see at least as well as the weights in force.
//!
//! Why: a window's solve cannot tell the plant's drift from what that window alone holds, its
//! measurement noise or a transient the model was never right about. Fitted, either moves the
//! weights away from a model that was right, and on a plant that does not move the moves add
//! up (the paper's setting takes a right LSTM from 0.20e-5 to 1.7e-5 in 100 s). A drift
//! persists from window to window, so an update that follows it also explains the windows just
//! before; one that fits a window's own noise does not. The gate keeps the last few windows'
//! samples (a bounded buffer, so memory stays constant) and the state estimate at their start,
//! and compares the two weight vectors on them, open loop from that state. A refused update is
//! still returned, as a candidate, and counted.

use super::config::GateSettings;
use crate::models::{AnyModel, ModelError, RecurrentModel};
use crate::plant::{Input, State};
use std::collections::VecDeque;

/// The recent held-out samples and the state estimate at the first of them.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ValidationGate {
    /// Samples kept: the last `windows` windows before the current one and, for the NNARX,
    /// the `lag` samples its first state is read from.
    capacity: usize,
    /// The NNARX's lag, 0 for the families whose state is estimated.
    lag: usize,
    /// Normalised samples, oldest first.
    pub(super) samples: VecDeque<(Input, State)>,
    /// State estimate at `samples[0]`, under the weights in force when it was reached.
    pub(super) start: Vec<f64>,
}

impl ValidationGate {
    /// A gate over `settings.windows` windows of `horizon` samples, for a model of NNARX lag
    /// `lag` (0 for the other families).
    pub(super) fn new(settings: GateSettings, horizon: usize, lag: usize) -> Self {
        Self { capacity: settings.windows * horizon + lag, lag, samples: VecDeque::new(), start: Vec::new() }
    }

    /// Most samples it holds.
    pub(super) fn capacity(&self) -> usize {
        self.capacity
    }

    /// Forgets every sample (after a gap in the stream).
    pub(super) fn clear(&mut self) {
        self.samples.clear();
        self.start.clear();
    }

    /// Takes the samples a window leaves behind, `state` being the estimate at the first of
    /// them; the oldest samples beyond the capacity are dropped, the start state run past them
    /// with `model`, the weights in force. (The NNARX reads its start state from the samples.)
    pub(super) fn record(&mut self, left: &[(Input, State)], state: &[f64], model: &AnyModel) {
        if self.samples.is_empty() {
            self.start = state.to_vec();
        }
        self.samples.extend(left.iter().copied());
        let mut next = vec![0.0; self.start.len()];
        while self.samples.len() > self.capacity {
            let Some((u, _)) = self.samples.pop_front() else { break };
            if self.lag == 0 {
                model.step(&self.start, &u, &mut next);
                std::mem::swap(&mut self.start, &mut next);
            }
        }
    }

    /// The squared prediction error on the held-out samples of `model` with weights `theta`;
    /// `None` while the gate holds none. The model's weights are left at `theta`.
    ///
    /// # Errors
    /// [`ModelError`] if `theta` does not fit the model.
    pub(super) fn cost(&self, model: &mut AnyModel, theta: &[f64]) -> Result<Option<f64>, ModelError> {
        if self.samples.len() <= self.lag {
            return Ok(None);
        }
        model.set_params(theta)?;
        let mut x = match model.as_nnarx() {
            Some(nnarx) if self.lag > 0 => {
                let history = self.samples.iter().take(self.lag);
                let ys: Vec<f64> = history.clone().flat_map(|(_, y)| *y).collect();
                let us: Vec<f64> = history.flat_map(|(u, _)| *u).collect();
                nnarx.state_from_history(&ys, &us)?
            }
            _ => self.start.clone(),
        };
        let mut next = vec![0.0; x.len()];
        let mut y = vec![0.0; model.n_outputs()];
        let mut cost = 0.0;
        for (u, measured) in self.samples.iter().skip(self.lag) {
            model.output(&x, u, &mut y);
            cost += y.iter().zip(measured).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
            model.step(&x, u, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        Ok(Some(cost))
    }
}
