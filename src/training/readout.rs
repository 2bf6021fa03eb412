//! Closed-form training of the echo state network: only its linear readout is trained, so the
//! open-loop loss is a linear least-squares problem in Θ, solved by ridge regression. The ridge
//! weight is chosen on the validation sequences from a small grid.

use super::objective::{simulation_loss, Series};
use super::trainer::{StopReason, TrainingError, TrainingOutcome};
use crate::models::{Esn, RecurrentModel, SequenceData};
use std::time::Instant;

/// Ridge weights tried, smallest first.
pub const RIDGE_GRID: [f64; 7] = [1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2];

/// Fits the readout on `training` after `washout` for every ridge weight of [`RIDGE_GRID`] and
/// keeps the one with the lowest validation loss.
///
/// # Errors
/// [`TrainingError`] if there is no data or every fit fails.
pub fn fit_esn_readout(
    esn: &mut Esn,
    training: &[Series],
    validation: &[Series],
    washout: usize,
) -> Result<(TrainingOutcome, f64), TrainingError> {
    if training.is_empty() {
        return Err(TrainingError::NoData("training"));
    }
    let validation = if validation.is_empty() { training } else { validation };
    let start = Instant::now();
    let x0 = esn.initial_state();
    let data: Vec<SequenceData<'_>> =
        training.iter().map(|s| SequenceData { x0: &x0, inputs: &s.inputs, targets: &s.outputs }).collect();
    let mut best: Option<(f64, f64, Vec<f64>)> = None;
    let mut last_error = None;
    for ridge in RIDGE_GRID {
        match esn.fit_readout_ridge(&data, washout, ridge) {
            Ok(()) => {
                let loss = simulation_loss(esn, validation, washout)?;
                if best.as_ref().is_none_or(|b| loss < b.0) {
                    best = Some((loss, ridge, esn.params().to_vec()));
                }
            }
            Err(e) => last_error = Some(e),
        }
    }
    let Some((validation_loss, ridge, theta)) = best else {
        return Err(last_error.map(TrainingError::from).unwrap_or(TrainingError::NoData("training")));
    };
    esn.set_params(&theta)?;
    let outcome = TrainingOutcome {
        epochs: 0,
        polish_iterations: 0,
        train_loss: simulation_loss(esn, training, washout)?,
        validation_loss,
        stop_reason: StopReason::Completed,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((outcome, ridge))
}
