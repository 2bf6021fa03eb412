//! lifelong's own simulation of a model on test inputs, written beside an export so that
//! any runtime that steps the exported graph can be checked against it (the repository's
//! tests do so with onnxruntime and CasADi).
//!
//! Two sequences of the same length: the first from the model's initial state, the second from
//! where the first ended, so that both the start and a state far from it are exercised, and
//! a runtime can step them together as a batch of two. The inputs hold random levels within
//! the normalisation's ranges for random spans, as an excitation does. Values are in the units
//! the graph takes: physical (through the model file's normalisation, as `lifelong eval` runs
//! a model) or normalised.

use super::ExportError;
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;
use crate::rng::Rng;
use serde::Serialize;

/// Samples per sequence.
pub const SAMPLES: usize = 200;
/// Longest span of one input level, in samples.
const LONGEST_HOLD: u64 = 20;

/// The check vector.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckVector {
    /// `"physical"` or `"normalised"`: the units of `inputs` and `outputs`.
    pub io_scaling: String,
    /// The sequences, each of [`SAMPLES`] samples.
    pub sequences: Vec<CheckSequence>,
}

/// One simulated sequence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckSequence {
    /// The state the sequence starts from, `x_0`.
    pub x0: Vec<f64>,
    /// `u_0 … u_{T-1}`.
    pub inputs: Vec<Vec<f64>>,
    /// `y_0 … y_{T-1}`, each read out before its input acts.
    pub outputs: Vec<Vec<f64>>,
    /// `x_1`, the state after one step.
    pub first_state: Vec<f64>,
    /// `x_T`, the state after the last step.
    pub final_state: Vec<f64>,
}

/// The check vector of `file`'s model from `seed`.
///
/// # Errors
/// [`ExportError::Model`] if the model refuses the inputs (it cannot for a checked model file).
pub fn check_vector(file: &ModelFile, normalised: bool, seed: u64) -> Result<CheckVector, ExportError> {
    let mut x0 = file.model.initial_state();
    let mut sequences = Vec::with_capacity(2);
    for stream in 0..2 {
        let sequence = simulate(file, normalised, &x0, &mut Rng::for_stream(seed, &[stream]))?;
        x0 = sequence.final_state.clone();
        sequences.push(sequence);
    }
    let io_scaling = if normalised { "normalised" } else { "physical" };
    Ok(CheckVector { io_scaling: io_scaling.into(), sequences })
}

fn simulate(
    file: &ModelFile,
    normalised: bool,
    x0: &[f64],
    rng: &mut Rng,
) -> Result<CheckSequence, ExportError> {
    let n = &file.normalisation;
    let model = &file.model;
    let nu = model.n_inputs();
    let mut level: Vec<f64> = vec![0.0; nu];
    let mut hold = 0;
    let mut inputs = Vec::with_capacity(SAMPLES);
    for _ in 0..SAMPLES {
        if hold == 0 {
            level.iter_mut().for_each(|z| *z = rng.uniform_in(-1.0, 1.0));
            hold = rng.integer_in(1, LONGEST_HOLD);
        }
        hold -= 1;
        // Physical inputs are the levels mapped into each input's range, as a plant sees them.
        let u = if normalised {
            level.clone()
        } else {
            level
                .iter()
                .zip(n.input_min.iter().zip(&n.input_max))
                .map(|(z, (lo, hi))| lo + 0.5 * (z + 1.0) * (hi - lo))
                .collect()
        };
        inputs.push(u);
    }
    let model_inputs: Vec<f64> =
        inputs.iter().flat_map(|u| if normalised { u.clone() } else { n.input(u) }).collect();
    let sim = model.simulate(x0, &model_inputs)?;
    let outputs = sim
        .outputs
        .chunks_exact(model.n_outputs())
        .map(|z| if normalised { z.to_vec() } else { n.denormalise_output(z) })
        .collect();
    let mut first_state = vec![0.0; model.n_states()];
    model.step(x0, &model_inputs[..nu], &mut first_state);
    Ok(CheckSequence { x0: x0.to_vec(), inputs, outputs, first_state, final_state: sim.final_state })
}
