//! The error measure of every table: mean squared error of the normalised outputs, per output
//! and averaged over outputs, over each sequence after a 10 s washout (the first 100 samples),
//! then averaged over sequences.
//!
//! The washout discards the model's transient from its arbitrary initial state, as the paper
//! (after Terzi et al. 2021) does. Normalising by the training set's output ranges makes the
//! four outputs, whose units span 0.1 wt% to hundreds of kelvin, weigh alike.

use super::Normalisation;
use crate::plant::{State, N_OUTPUTS, OUTPUT_NAMES};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Samples discarded at the start of each sequence before the error is measured (10 s).
pub const WASHOUT_SAMPLES: usize = 100;

/// Per-output and average MSE of normalised outputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct OutputErrors {
    /// Level of reactor 2.
    #[serde(rename = "H2")]
    pub h2: f64,
    /// Mass fraction of A.
    #[serde(rename = "xA2")]
    pub xa2: f64,
    /// Mass fraction of B.
    #[serde(rename = "xB2")]
    pub xb2: f64,
    /// Temperature.
    #[serde(rename = "T2")]
    pub t2: f64,
    /// Mean of the four.
    pub avg: f64,
}

impl OutputErrors {
    /// From per-output values; the average is their mean.
    pub fn from_per_output(e: [f64; N_OUTPUTS]) -> Self {
        Self { h2: e[0], xa2: e[1], xb2: e[2], t2: e[3], avg: e.iter().sum::<f64>() / N_OUTPUTS as f64 }
    }

    /// The per-output values in output order.
    pub fn per_output(&self) -> [f64; N_OUTPUTS] {
        [self.h2, self.xa2, self.xb2, self.t2]
    }

    /// Names of the per-output values, in order.
    pub fn names() -> [&'static str; N_OUTPUTS] {
        OUTPUT_NAMES
    }
}

/// Per-output MSE of one sequence in normalised units, after `washout` samples.
/// `predicted` and `measured` are physical outputs of the same length.
pub fn sequence_mse(
    predicted: &[State],
    measured: &[State],
    normalisation: &Normalisation,
    washout: usize,
) -> [f64; N_OUTPUTS] {
    assert_eq!(predicted.len(), measured.len(), "prediction and measurement lengths differ");
    assert!(predicted.len() > washout, "sequence not longer than the washout");
    let mut sum = [0.0; N_OUTPUTS];
    for (p, m) in predicted.iter().zip(measured).skip(washout) {
        let (p, m) = (normalisation.output(p), normalisation.output(m));
        for i in 0..N_OUTPUTS {
            sum[i] += (p[i] - m[i]).powi(2);
        }
    }
    let n = (predicted.len() - washout) as f64;
    sum.map(|s| s / n)
}

/// The table measure over several sequences: the mean of their per-output MSEs.
pub fn mean_over_sequences(per_sequence: &[[f64; N_OUTPUTS]]) -> OutputErrors {
    let mut sum = [0.0; N_OUTPUTS];
    for e in per_sequence {
        for i in 0..N_OUTPUTS {
            sum[i] += e[i];
        }
    }
    OutputErrors::from_per_output(sum.map(|s| s / per_sequence.len().max(1) as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn washout_is_skipped_and_units_are_normalised() {
        let n = Normalisation {
            input_min: [0.0; 6],
            input_max: [1.0; 6],
            output_min: [0.0; 4],
            output_max: [2.0, 4.0, 2.0, 2.0],
        };
        let measured = vec![[1.0; 4]; 4];
        let mut predicted = measured.clone();
        predicted[0] = [100.0; 4]; // inside the washout: ignored
        predicted[2][1] = 2.0; // one sample off by 1 physical unit = 0.5 normalised
        let e = sequence_mse(&predicted, &measured, &n, 1);
        assert_eq!(e, [0.0, 0.25 / 3.0, 0.0, 0.0]);
        let table = mean_over_sequences(&[e, [0.0; 4]]);
        assert!((table.xa2 - 0.125 / 3.0).abs() < 1e-15);
        assert!((table.avg - table.xa2 / 4.0).abs() < 1e-15);
    }
}
