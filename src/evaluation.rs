//! Open-loop prediction of a trained model on plant sequences, and the table error measure.

use crate::data::{mean_over_sequences, sequence_mse, Normalisation, OutputErrors, Sequence};
use crate::model_file::ModelFile;
use crate::models::{ModelError, RecurrentModel};
use crate::training::Series;
use rayon::prelude::*;

/// A sequence in the model's normalised units.
pub fn to_series(sequence: &Sequence, normalisation: &Normalisation) -> Series {
    Series { inputs: normalisation.inputs_flat(sequence), outputs: normalisation.outputs_flat(sequence) }
}

/// The model's open-loop prediction of a sequence's outputs, in physical units, from the
/// model's initial state.
pub fn predict(file: &ModelFile, sequence: &Sequence) -> Result<Vec<Vec<f64>>, ModelError> {
    let inputs = file.normalisation.inputs_flat(sequence);
    let sim = file.model.simulate(&file.model.initial_state(), &inputs)?;
    Ok(sim
        .outputs
        .chunks_exact(file.model.n_outputs())
        .map(|z| file.normalisation.denormalise_output(z))
        .collect())
}

/// The table measure of `file` on `sequences`: per-output MSE of outputs normalised by
/// `measure` (the dataset's normalisation), after `washout` samples, averaged over sequences.
pub fn evaluate(
    file: &ModelFile,
    sequences: &[Sequence],
    measure: &Normalisation,
    washout: usize,
) -> Result<OutputErrors, ModelError> {
    let per_sequence: Vec<Result<Vec<f64>, ModelError>> = sequences
        .par_iter()
        .map(|s| Ok(sequence_mse(&predict(file, s)?, &s.outputs, measure, washout)))
        .collect();
    let per_sequence: Vec<Vec<f64>> = per_sequence.into_iter().collect::<Result<_, _>>()?;
    Ok(mean_over_sequences(&per_sequence, &file.signals.output_names()))
}
