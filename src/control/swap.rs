//! Which versions of the weights the controller takes, and the record of it.
//!
//! Only weights in force at the adapter (`accepted: true`) are offered to the model; they wait
//! until the next step boundary, so that one step is solved with one model. With a check window
//! W, a version is taken only if it explains the last W samples at least as well as the one in
//! force: both simulated from the state estimate of W samples ago over the inputs applied
//! since, scored on the controlled outputs measured since. This makes a swap never worse for the
//! controller on the data it has just seen, at the price of lagging the adapter.

use std::collections::VecDeque;

use crate::models::RecurrentModel;

/// What became of an offered version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Offer {
    /// It waits for the next step boundary (replacing an earlier one still waiting).
    Queued,
    /// Refused: the adapter did not put it in force.
    NotAccepted,
    /// Refused: wrong length, non-finite values, or not newer than the version in force.
    Invalid,
}

/// Counts of the versions offered and what became of them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SwapCounters {
    /// Versions offered.
    pub offered: u64,
    /// Versions that went into force.
    pub taken: u64,
    /// Refused as not accepted by the adapter.
    pub not_accepted: u64,
    /// Refused as malformed or old.
    pub invalid: u64,
    /// Refused by the check window: worse than the version in force on the last W samples.
    pub worse: u64,
    /// Queued but replaced by a newer one before a step boundary.
    pub superseded: u64,
}

/// One past sample in model units: the state estimate before it, its input and its output.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Past {
    pub(crate) x: Vec<f64>,
    pub(crate) u: Vec<f64>,
    pub(crate) y: Vec<f64>,
}

/// Mean squared error over `outputs` of `model` simulated over `history` from the estimate
/// at its start; samples whose measurement is missing are skipped.
pub(crate) fn history_error(model: &dyn RecurrentModel, history: &VecDeque<Past>, outputs: &[usize]) -> f64 {
    let Some(first) = history.front() else {
        return 0.0;
    };
    let mut x = first.x.clone();
    let mut next = vec![0.0; x.len()];
    let mut y = vec![0.0; model.n_outputs()];
    let (mut sum, mut count) = (0.0, 0usize);
    for past in history {
        model.output(&x, &past.u, &mut y);
        for &c in outputs {
            if past.y[c].is_finite() {
                sum += (y[c] - past.y[c]).powi(2);
                count += 1;
            }
        }
        model.step(&x, &past.u, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    if count == 0 {
        0.0
    } else if sum.is_finite() {
        sum / count as f64
    } else {
        f64::INFINITY
    }
}
