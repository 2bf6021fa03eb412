//! Loss and gradient over many sequences, in parallel on all cores, with a reduction in a fixed
//! order so that the result does not depend on the number of threads.

use crate::models::{ModelError, RecurrentModel, Workspace};
use rayon::prelude::*;

/// One normalised sequence: inputs and measured outputs, flat and row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// u_0 … u_{T-1}, `T * n_inputs` values.
    pub inputs: Vec<f64>,
    /// y_0 … y_{T-1}, `T * n_outputs` values.
    pub outputs: Vec<f64>,
}

/// A part of a series: `len` samples from `start`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// Which series.
    pub series: usize,
    /// First sample.
    pub start: usize,
    /// Number of samples.
    pub len: usize,
}

/// Mean loss and mean gradient of `model` over `windows`, each simulated from the model's
/// initial state and scored after `washout` samples.
pub fn loss_and_gradient<M: RecurrentModel + ?Sized>(
    model: &M,
    series: &[Series],
    windows: &[Window],
    washout: usize,
) -> Result<(f64, Vec<f64>), ModelError> {
    let (nu, ny, np) = (model.n_inputs(), model.n_outputs(), model.n_params());
    let x0 = model.initial_state();
    let parts: Vec<Result<(f64, Vec<f64>), ModelError>> = windows
        .par_iter()
        .map_init(Workspace::new, |workspace, w| {
            let s = &series[w.series];
            let inputs = &s.inputs[w.start * nu..(w.start + w.len) * nu];
            let targets = &s.outputs[w.start * ny..(w.start + w.len) * ny];
            let mut grad = vec![0.0; np];
            let loss = model.loss_and_gradient_in(workspace, &x0, inputs, targets, washout, &mut grad)?;
            Ok((loss, grad))
        })
        .collect();
    let mut total = 0.0;
    let mut grad = vec![0.0; np];
    for part in parts {
        let (loss, g) = part?;
        total += loss;
        grad.iter_mut().zip(&g).for_each(|(a, b)| *a += b);
    }
    let n = windows.len().max(1) as f64;
    grad.iter_mut().for_each(|g| *g /= n);
    Ok((total / n, grad))
}

/// The whole of every series, as windows.
pub fn whole(series: &[Series], n_inputs: usize) -> Vec<Window> {
    series
        .iter()
        .enumerate()
        .map(|(i, s)| Window { series: i, start: 0, len: s.inputs.len() / n_inputs })
        .collect()
}

/// Mean over series of the open-loop simulation MSE after `washout` (averaged over outputs):
/// the table measure in normalised units, without a gradient.
pub fn simulation_loss<M: RecurrentModel + ?Sized>(
    model: &M,
    series: &[Series],
    washout: usize,
) -> Result<f64, ModelError> {
    let ny = model.n_outputs();
    let x0 = model.initial_state();
    let losses: Vec<Result<f64, ModelError>> = series
        .par_iter()
        .map(|s| {
            let sim = model.simulate(&x0, &s.inputs)?;
            let skip = washout * ny;
            let n = sim.outputs.len().saturating_sub(skip).max(1);
            Ok(sim.outputs[skip..].iter().zip(&s.outputs[skip..]).map(|(p, m)| (p - m).powi(2)).sum::<f64>()
                / n as f64)
        })
        .collect();
    let mut total = 0.0;
    for l in losses {
        total += l?;
    }
    Ok(total / series.len().max(1) as f64)
}
