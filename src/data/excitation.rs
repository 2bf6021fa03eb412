//! The excitation protocol: every input piecewise constant, each level held for a random whole
//! number of samples, levels uniform in the input's range.

use crate::plant::System;
use crate::rng::Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Ranges and hold times of the excitation; the normalisation maps these ranges to [-1, 1].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Excitation {
    /// Per input, in the signals' order: lowest level.
    pub input_min: Vec<f64>,
    /// Per input: highest level.
    pub input_max: Vec<f64>,
    /// Shortest hold of a level, in samples.
    pub hold_min: u64,
    /// Longest hold of a level, in samples (included).
    pub hold_max: u64,
}

impl Excitation {
    /// The protocol of the paper's data sets and of the reference vectors.
    pub fn paper() -> Self {
        Self {
            input_min: vec![20.0, 0.5, 0.25, 400.0, 3.0, -200.0],
            input_max: vec![30.0, 0.7, 0.45, 440.0, 7.0, 200.0],
            hold_min: 20,
            hold_max: 200,
        }
    }

    /// A simulated plant's protocol: the paper's for reactor 2; for the quadruple tank each
    /// pump voltage uniform in [2, 4] V, held 10 to 100 samples (20 to 200 s).
    pub fn benchmark(system: System) -> Self {
        match system {
            System::Reactor2 => Self::paper(),
            System::Quadtank => {
                Self { input_min: vec![2.0, 2.0], input_max: vec![4.0, 4.0], hold_min: 10, hold_max: 100 }
            }
        }
    }

    /// The same protocol restricted to a band of `fraction` of each range around its midpoint
    /// (the narrow-excitation experiments).
    pub fn narrowed(&self, fraction: f64) -> Self {
        let mut narrow = self.clone();
        for j in 0..self.input_min.len() {
            let mid = 0.5 * (self.input_min[j] + self.input_max[j]);
            let half = 0.5 * fraction * (self.input_max[j] - self.input_min[j]);
            narrow.input_min[j] = mid - half;
            narrow.input_max[j] = mid + half;
        }
        narrow
    }

    /// `n` samples of excitation. Inputs are drawn one after the other (all of the first
    /// input's levels and holds, then the second's, …), each level before its hold length.
    pub fn generate(&self, rng: &mut Rng, n: usize) -> Vec<Vec<f64>> {
        let n_inputs = self.input_min.len();
        let mut inputs = vec![vec![0.0; n_inputs]; n];
        for j in 0..n_inputs {
            let mut k = 0;
            while k < n {
                let level = rng.uniform_in(self.input_min[j], self.input_max[j]);
                let hold = rng.integer_in(self.hold_min, self.hold_max) as usize;
                for row in inputs.iter_mut().skip(k).take(hold) {
                    row[j] = level;
                }
                k += hold;
            }
        }
        inputs
    }
}

impl Default for Excitation {
    fn default() -> Self {
        Self::paper()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_stay_in_range_and_hold_long_enough() {
        let e = Excitation::paper();
        let inputs = e.generate(&mut Rng::new(3), 5000);
        for j in 0..e.input_min.len() {
            let mut run = 1;
            let mut runs = vec![];
            for k in 1..inputs.len() {
                let v = inputs[k][j];
                assert!(v >= e.input_min[j] && v < e.input_max[j]);
                if v == inputs[k - 1][j] {
                    run += 1;
                } else {
                    runs.push(run);
                    run = 1;
                }
            }
            // Every completed hold is within [20, 200] samples.
            assert!(runs.iter().all(|&r| (20..=200).contains(&r)), "{runs:?}");
            assert!(runs.len() > 10);
        }
    }
}
