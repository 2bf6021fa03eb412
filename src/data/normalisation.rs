//! Min-max normalisation: inputs to [-1, 1] by their excitation ranges, outputs to [-1, 1] by
//! the training set's extremes. Models see only normalised signals.

use super::Sequence;
use crate::plant::{Input, State, N_INPUTS, N_OUTPUTS};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The affine maps between physical and normalised signals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Normalisation {
    /// Physical value of each input (H1, xA1, xB1, T1, F20, Q2) mapped to -1.
    pub input_min: [f64; N_INPUTS],
    /// Physical value of each input mapped to +1.
    pub input_max: [f64; N_INPUTS],
    /// Physical value of each output (H2, xA2, xB2, T2) mapped to -1.
    pub output_min: [f64; N_OUTPUTS],
    /// Physical value of each output mapped to +1.
    pub output_max: [f64; N_OUTPUTS],
}

fn to_unit(v: f64, lo: f64, hi: f64) -> f64 {
    2.0 * (v - lo) / (hi - lo) - 1.0
}

fn from_unit(z: f64, lo: f64, hi: f64) -> f64 {
    lo + 0.5 * (z + 1.0) * (hi - lo)
}

impl Normalisation {
    /// Input ranges as given, output ranges the min and max over every sample of `sequences`.
    pub fn fit(input_min: [f64; N_INPUTS], input_max: [f64; N_INPUTS], sequences: &[Sequence]) -> Self {
        let mut output_min = [f64::INFINITY; N_OUTPUTS];
        let mut output_max = [f64::NEG_INFINITY; N_OUTPUTS];
        for y in sequences.iter().flat_map(|s| &s.outputs) {
            for i in 0..N_OUTPUTS {
                output_min[i] = output_min[i].min(y[i]);
                output_max[i] = output_max[i].max(y[i]);
            }
        }
        Self { input_min, input_max, output_min, output_max }
    }

    /// Normalised input.
    pub fn input(&self, u: &Input) -> Input {
        std::array::from_fn(|j| to_unit(u[j], self.input_min[j], self.input_max[j]))
    }

    /// Normalised output.
    pub fn output(&self, y: &State) -> State {
        std::array::from_fn(|i| to_unit(y[i], self.output_min[i], self.output_max[i]))
    }

    /// Physical output from a normalised one.
    pub fn denormalise_output(&self, z: &State) -> State {
        std::array::from_fn(|i| from_unit(z[i], self.output_min[i], self.output_max[i]))
    }

    /// A sequence's normalised inputs, flat and row-major (sample k at `[6k..6k+6]`).
    pub fn inputs_flat(&self, sequence: &Sequence) -> Vec<f64> {
        sequence.inputs.iter().flat_map(|u| self.input(u)).collect()
    }

    /// A sequence's normalised outputs, flat and row-major (sample k at `[4k..4k+4]`).
    pub fn outputs_flat(&self, sequence: &Sequence) -> Vec<f64> {
        sequence.outputs.iter().flat_map(|y| self.output(y)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_map_to_unit_interval_and_back() {
        let seq = Sequence {
            inputs: vec![[20.0, 0.5, 0.25, 400.0, 3.0, -200.0]; 2],
            outputs: vec![[30.0, 0.4, 0.3, 390.0], [40.0, 0.6, 0.5, 430.0]],
        };
        let n = Normalisation::fit(
            [20.0, 0.5, 0.25, 400.0, 3.0, -200.0],
            [30.0, 0.7, 0.45, 440.0, 7.0, 200.0],
            std::slice::from_ref(&seq),
        );
        assert!(n.input(&seq.inputs[0]).iter().all(|&z| (z + 1.0).abs() < 1e-12));
        assert_eq!(n.output(&seq.outputs[0]), [-1.0; 4]);
        assert_eq!(n.output(&seq.outputs[1]), [1.0; 4]);
        let mid = n.denormalise_output(&[0.0; 4]);
        assert!((mid[0] - 35.0).abs() < 1e-12 && (mid[3] - 410.0).abs() < 1e-12);
    }
}
