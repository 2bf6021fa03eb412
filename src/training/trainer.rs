//! The offline training loop: Adam on shuffled truncated subsequences with early stopping on
//! held-out sequences, an optional δISS penalty, then an optional L-BFGS polish on the full
//! sequences. The best weights by validation loss are what the model ends with, whatever
//! stops the run (convergence, patience, budget, or the observer's request).

use super::objective::{loss_and_gradient, simulation_loss, whole, Series, Window};
use super::optimisers::{dot, Adam, Lbfgs, LbfgsPoint};
use super::{TrainingConfig, TrainingSettingsError};
use crate::models::{ModelError, RecurrentModel};
use crate::rng::Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Which stage of training a report is from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Adam on subsequences.
    Adam,
    /// L-BFGS on the full sequences.
    Polish,
}

/// Progress after one epoch (Adam) or one iteration (polish).
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Stage.
    pub phase: Phase,
    /// Epoch or iteration number, from 1.
    pub iteration: usize,
    /// Its maximum.
    pub of: usize,
    /// Training loss of this epoch (mean over its batches) or of the full sequences.
    pub train_loss: f64,
    /// Validation loss (open-loop MSE of the held-out sequences after the washout).
    pub validation_loss: f64,
    /// Best validation loss so far.
    pub best_validation_loss: f64,
    /// δISS residual of the current weights, if the family has one.
    pub stability_residual: Option<f64>,
    /// Seconds since training started.
    pub elapsed_s: f64,
}

/// What the observer wants after a report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop now, keeping the best weights so far.
    Stop,
}

/// Receives progress; a progress bar, a log, or a test.
pub trait Observer {
    /// Called after every epoch and polish iteration.
    fn report(&mut self, progress: &Progress) -> Control;
}

/// An observer that ignores everything.
pub struct Silent;

impl Observer for Silent {
    fn report(&mut self, _: &Progress) -> Control {
        Control::Continue
    }
}

pub use crate::model_file::{StopReason, TrainingOutcome};

/// Why training could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainingError {
    /// A setting is out of range.
    #[error("invalid training settings: {0}")]
    Config(#[from] TrainingSettingsError),
    /// There is nothing to train on or validate with.
    #[error("no {0} sequences")]
    NoData(&'static str),
    /// The model refused the data or produced non-finite values.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Splits sequences into training and validation parts: the last `fraction` (at least one when
/// `fraction > 0`) validate.
pub fn split_validation(series: Vec<Series>, fraction: f64) -> (Vec<Series>, Vec<Series>) {
    let n_val = if fraction > 0.0 { ((series.len() as f64 * fraction).ceil() as usize).max(1) } else { 0 };
    let mut train = series;
    let validation = train.split_off(train.len().saturating_sub(n_val));
    (train, validation)
}

struct Best {
    theta: Vec<f64>,
    validation: f64,
}

impl Best {
    fn offer(&mut self, theta: &[f64], validation: f64) -> bool {
        if validation < self.validation {
            self.theta.copy_from_slice(theta);
            self.validation = validation;
            true
        } else {
            false
        }
    }
}

/// Trains `model` in place and leaves it with the best weights found.
///
/// # Errors
/// [`TrainingError`] for bad settings, no data, or data the model refuses.
pub fn train<M: RecurrentModel + Clone>(
    model: &mut M,
    training: &[Series],
    validation: &[Series],
    config: &TrainingConfig,
    observer: &mut dyn Observer,
) -> Result<TrainingOutcome, TrainingError> {
    config.validate().map_err(TrainingError::Config)?;
    if training.is_empty() {
        return Err(TrainingError::NoData("training"));
    }
    // Without held-out data, early stopping watches the training sequences themselves.
    let validation = if validation.is_empty() { training } else { validation };
    let start = Instant::now();
    let over_budget = || config.max_seconds > 0.0 && start.elapsed().as_secs_f64() > config.max_seconds;
    let mut best = Best { theta: model.params().to_vec(), validation: f64::INFINITY };
    best.offer(model.params(), simulation_loss(model, validation, config.washout)?);
    let mut stop_reason = StopReason::Completed;
    let mut rng = Rng::new(config.seed ^ 0x7261_696E);
    let mut adam = Adam::new(model.n_params());
    let mut theta = model.params().to_vec();
    let mut epochs = 0;
    let mut since_best = 0;
    let nu = model.n_inputs();

    'adam: for epoch in 1..=config.epochs {
        let windows = cut_windows(training, nu, config, &mut rng);
        let progress = epoch as f64 / config.epochs.max(1) as f64;
        let lr = config.final_learning_rate
            + 0.5
                * (config.learning_rate - config.final_learning_rate)
                * (1.0 + (std::f64::consts::PI * progress).cos());
        let mut epoch_loss = 0.0;
        for batch in windows.chunks(config.batch_size) {
            let (loss, mut grad) = loss_and_gradient(model, training, batch, config.subsequence_washout)?;
            epoch_loss += loss * batch.len() as f64;
            let _ = add_stability_penalty(model, config, &mut grad);
            let norm = dot(&grad, &grad).sqrt();
            if norm > config.clip_norm {
                grad.iter_mut().for_each(|g| *g *= config.clip_norm / norm);
            }
            adam.step(&mut theta, &grad, lr);
            model.set_params(&theta)?;
        }
        epochs = epoch;
        let validation_loss = simulation_loss(model, validation, config.washout)?;
        since_best = if best.offer(&theta, validation_loss) { 0 } else { since_best + 1 };
        let report = Progress {
            phase: Phase::Adam,
            iteration: epoch,
            of: config.epochs,
            train_loss: epoch_loss / windows.len().max(1) as f64,
            validation_loss,
            best_validation_loss: best.validation,
            stability_residual: model.stability_residual(),
            elapsed_s: start.elapsed().as_secs_f64(),
        };
        if observer.report(&report) == Control::Stop {
            stop_reason = StopReason::Interrupted;
            break 'adam;
        }
        if over_budget() {
            stop_reason = StopReason::Budget;
            break 'adam;
        }
        if since_best >= config.patience {
            stop_reason = StopReason::EarlyStopping;
            break 'adam;
        }
    }
    model.set_params(&best.theta)?;

    let mut polish_iterations = 0;
    if config.polish_iterations > 0
        && matches!(stop_reason, StopReason::Completed | StopReason::EarlyStopping)
    {
        let (iterations, reason) = polish(model, training, validation, config, &mut best, observer, &start)?;
        polish_iterations = iterations;
        if reason != StopReason::Completed {
            stop_reason = reason;
        }
        model.set_params(&best.theta)?;
    }
    let train_loss = simulation_loss(model, training, config.washout)?;
    Ok(TrainingOutcome {
        epochs,
        polish_iterations,
        train_loss,
        validation_loss: best.validation,
        stop_reason,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Cuts every series into subsequences of `subsequence_len` that overlap by the washout, from a
/// random phase, and shuffles them.
fn cut_windows(series: &[Series], nu: usize, config: &TrainingConfig, rng: &mut Rng) -> Vec<Window> {
    let len = config.subsequence_len;
    let stride = len - config.subsequence_washout;
    let mut windows = Vec::new();
    for (i, s) in series.iter().enumerate() {
        let samples = s.inputs.len() / nu;
        if samples <= len {
            windows.push(Window { series: i, start: 0, len: samples });
            continue;
        }
        let mut start = rng.integer_in(0, (samples - len).min(stride) as u64) as usize;
        while start + len <= samples {
            windows.push(Window { series: i, start, len });
            start += stride;
        }
    }
    for i in (1..windows.len()).rev() {
        let j = rng.integer_in(0, i as u64) as usize;
        windows.swap(i, j);
    }
    windows
}

/// Adds the gradient of `stability_penalty · max(0, r(Θ) + margin)²`, with r the family's δISS
/// residual: its closed-form gradient where the family has one (the LSTM), central differences
/// otherwise; it is only needed while the condition is violated or nearly so.
///
/// Returns the penalty's value.
fn add_stability_penalty<M: RecurrentModel + Clone>(
    model: &M,
    config: &TrainingConfig,
    grad: &mut [f64],
) -> f64 {
    if config.stability_penalty == 0.0 {
        return 0.0;
    }
    let Some(r) = model.stability_residual() else { return 0.0 };
    let excess = r + config.stability_margin;
    if excess <= 0.0 {
        return 0.0;
    }
    let scale = 2.0 * config.stability_penalty * excess;
    if let Some(dr) = model.stability_residual_gradient() {
        grad.iter_mut().zip(&dr).for_each(|(g, d)| *g += scale * d);
        return config.stability_penalty * excess * excess;
    }
    let mut probe = model.clone();
    let mut theta = model.params().to_vec();
    let h = 1e-6;
    for i in 0..theta.len() {
        let original = theta[i];
        theta[i] = original + h;
        let up = probe.set_params(&theta).ok().and_then(|_| probe.stability_residual());
        theta[i] = original - h;
        let down = probe.set_params(&theta).ok().and_then(|_| probe.stability_residual());
        theta[i] = original;
        if let (Some(up), Some(down)) = (up, down) {
            grad[i] += scale * (up - down) / (2.0 * h);
        }
    }
    config.stability_penalty * excess * excess
}

/// L-BFGS with a strong-Wolfe line search on the full training sequences (plus the δISS
/// penalty when it is on).
fn polish<M: RecurrentModel + Clone>(
    model: &mut M,
    training: &[Series],
    validation: &[Series],
    config: &TrainingConfig,
    best: &mut Best,
    observer: &mut dyn Observer,
    start: &Instant,
) -> Result<(usize, StopReason), TrainingError> {
    let windows = whole(training, model.n_inputs());
    let theta = best.theta.clone();
    model.set_params(&theta)?;
    let (mut f, mut g) = loss_and_gradient(model, training, &windows, config.washout)?;
    f += add_stability_penalty(model, config, &mut g);
    let mut point = LbfgsPoint { theta, value: f, gradient: g };
    let mut lbfgs = Lbfgs::new(config.polish_memory);
    let mut failures = 0;
    for iteration in 1..=config.polish_iterations {
        let mut failure = None;
        let moved = lbfgs.iterate(&mut point, 20, |trial| {
            model.set_params(trial).ok()?;
            match loss_and_gradient(model, training, &windows, config.washout) {
                Ok((loss, mut grad)) => {
                    let penalty = add_stability_penalty(model, config, &mut grad);
                    Some((loss + penalty, grad))
                }
                Err(e) => {
                    failure.get_or_insert(e);
                    None
                }
            }
        });
        if let Some(e) = failure.filter(|_| !moved) {
            return Err(e.into());
        }
        if !moved {
            model.set_params(&point.theta)?;
            lbfgs.reset();
            failures += 1;
            if failures >= 2 {
                return Ok((iteration, StopReason::Converged));
            }
            continue;
        }
        failures = 0;
        model.set_params(&point.theta)?;
        let validation_loss = simulation_loss(model, validation, config.washout)?;
        best.offer(&point.theta, validation_loss);
        let report = Progress {
            phase: Phase::Polish,
            iteration,
            of: config.polish_iterations,
            train_loss: point.value,
            validation_loss,
            best_validation_loss: best.validation,
            stability_residual: model.stability_residual(),
            elapsed_s: start.elapsed().as_secs_f64(),
        };
        if observer.report(&report) == Control::Stop {
            return Ok((iteration, StopReason::Interrupted));
        }
        if config.max_seconds > 0.0 && start.elapsed().as_secs_f64() > config.max_seconds {
            return Ok((iteration, StopReason::Budget));
        }
    }
    Ok((config.polish_iterations, StopReason::Completed))
}
