//! Min-max normalisation: inputs to [-1, 1] by their excitation ranges, outputs to [-1, 1] by
//! the training set's extremes. Models see only normalised signals.

use super::Sequence;
use crate::signals::Signals;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The affine maps between physical and normalised signals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Normalisation {
    /// Physical value of each input, in the signals' order, mapped to -1.
    pub input_min: Vec<f64>,
    /// Physical value of each input mapped to +1.
    pub input_max: Vec<f64>,
    /// Physical value of each output, in the signals' order, mapped to -1.
    pub output_min: Vec<f64>,
    /// Physical value of each output mapped to +1.
    pub output_max: Vec<f64>,
}

fn to_unit(v: f64, lo: f64, hi: f64) -> f64 {
    2.0 * (v - lo) / (hi - lo) - 1.0
}

fn from_unit(z: f64, lo: f64, hi: f64) -> f64 {
    lo + 0.5 * (z + 1.0) * (hi - lo)
}

impl Normalisation {
    /// Input ranges as given, output ranges the min and max over every sample of `sequences`.
    pub fn fit(input_min: Vec<f64>, input_max: Vec<f64>, sequences: &[Sequence]) -> Self {
        let (output_min, output_max) = extremes(sequences.iter().flat_map(|s| &s.outputs));
        Self { input_min, input_max, output_min, output_max }
    }

    /// Input ranges from the signal description where it gives them, else the inputs' extremes
    /// in `sequences`; output ranges their extremes. A signal that never moves would map to a
    /// division by zero, so a flat one is widened by one unit each side.
    pub fn fit_to(signals: &Signals, sequences: &[Sequence]) -> Self {
        let (mut input_min, mut input_max) = extremes(sequences.iter().flat_map(|s| &s.inputs));
        for (j, signal) in signals.inputs.iter().enumerate() {
            if let Some((lo, hi)) = signal.range() {
                (input_min[j], input_max[j]) = (lo, hi);
            }
        }
        let (output_min, output_max) = extremes(sequences.iter().flat_map(|s| &s.outputs));
        let mut n = Self { input_min, input_max, output_min, output_max };
        let widen = |lo: &mut Vec<f64>, hi: &mut Vec<f64>| {
            for (lo, hi) in lo.iter_mut().zip(hi.iter_mut()) {
                if *lo >= *hi {
                    (*lo, *hi) = (*lo - 1.0, *hi + 1.0);
                }
            }
        };
        widen(&mut n.input_min, &mut n.input_max);
        widen(&mut n.output_min, &mut n.output_max);
        n
    }

    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.input_min.len()
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.output_min.len()
    }

    /// Normalised input.
    pub fn input(&self, u: &[f64]) -> Vec<f64> {
        self.input_iter(u).collect()
    }

    fn input_iter<'a>(&'a self, u: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        u.iter().zip(self.input_min.iter().zip(&self.input_max)).map(|(&v, (&lo, &hi))| to_unit(v, lo, hi))
    }

    fn output_iter<'a>(&'a self, y: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        y.iter().zip(self.output_min.iter().zip(&self.output_max)).map(|(&v, (&lo, &hi))| to_unit(v, lo, hi))
    }

    /// Normalised output.
    pub fn output(&self, y: &[f64]) -> Vec<f64> {
        self.output_iter(y).collect()
    }

    /// Physical output from a normalised one.
    pub fn denormalise_output(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .zip(self.output_min.iter().zip(&self.output_max))
            .map(|(&v, (&lo, &hi))| from_unit(v, lo, hi))
            .collect()
    }

    /// A sequence's normalised inputs, flat and row-major (sample k at `[n_u k..n_u (k+1)]`).
    pub fn inputs_flat(&self, sequence: &Sequence) -> Vec<f64> {
        sequence.inputs.iter().flat_map(|u| self.input_iter(u)).collect()
    }

    /// A sequence's normalised outputs, flat and row-major (sample k at `[n_y k..n_y (k+1)]`).
    pub fn outputs_flat(&self, sequence: &Sequence) -> Vec<f64> {
        sequence.outputs.iter().flat_map(|y| self.output_iter(y)).collect()
    }
}

/// Per-column min and max over rows (empty when there is no row).
fn extremes<'a>(rows: impl Iterator<Item = &'a Vec<f64>>) -> (Vec<f64>, Vec<f64>) {
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for row in rows {
        if lo.is_empty() {
            (lo, hi) = (vec![f64::INFINITY; row.len()], vec![f64::NEG_INFINITY; row.len()]);
        }
        for (i, &v) in row.iter().enumerate() {
            lo[i] = lo[i].min(v);
            hi[i] = hi[i].max(v);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_map_to_unit_interval_and_back() {
        let seq = Sequence {
            inputs: vec![vec![20.0, 0.5, 0.25, 400.0, 3.0, -200.0]; 2],
            outputs: vec![vec![30.0, 0.4, 0.3, 390.0], vec![40.0, 0.6, 0.5, 430.0]],
        };
        let n = Normalisation::fit(
            vec![20.0, 0.5, 0.25, 400.0, 3.0, -200.0],
            vec![30.0, 0.7, 0.45, 440.0, 7.0, 200.0],
            std::slice::from_ref(&seq),
        );
        assert_eq!(Normalisation::fit_to(&Signals::reactor2(), std::slice::from_ref(&seq)), n);
        assert!(n.input(&seq.inputs[0]).iter().all(|&z| (z + 1.0).abs() < 1e-12));
        assert_eq!(n.output(&seq.outputs[0]), [-1.0; 4]);
        assert_eq!(n.output(&seq.outputs[1]), [1.0; 4]);
        let mid = n.denormalise_output(&[0.0; 4]);
        assert!((mid[0] - 35.0).abs() < 1e-12 && (mid[3] - 410.0).abs() < 1e-12);
    }

    #[test]
    fn inputs_without_a_range_take_the_data_and_a_flat_signal_is_widened() {
        let signals =
            Signals::from_toml("name = 'p'\ntau = 1.0\n[[inputs]]\nname = 'u'\n[[outputs]]\nname = 'y'\n")
                .unwrap();
        let seq = Sequence { inputs: vec![vec![1.0], vec![3.0]], outputs: vec![vec![5.0], vec![5.0]] };
        let n = Normalisation::fit_to(&signals, &[seq]);
        assert_eq!((n.input_min, n.input_max), (vec![1.0], vec![3.0]));
        assert_eq!((n.output_min, n.output_max), (vec![4.0], vec![6.0]));
    }
}
