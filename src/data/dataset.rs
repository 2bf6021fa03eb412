//! The paper's data sets: 100 training and 36 test sequences of the nominal plant, 35
//! drift-validation sequences of the drifted plant (kA = 0.326), 1000 samples each, and the
//! manifest that says how they were made and how to normalise them.

use super::{Excitation, Normalisation, Sequence, WASHOUT_SAMPLES};
use crate::plant::{self, Parameters, Plant, State, INPUT_NAMES, OUTPUT_NAMES, TAU};
use crate::rng::Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Version of the manifest format; bumped on any incompatible change.
pub const DATASET_FORMAT_VERSION: u32 = 1;

/// The three parts of a dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Nominal plant, used to fit the models and the output normalisation.
    Train,
    /// Nominal plant, held out: the "before drift" column of Table II.
    Test,
    /// Drifted plant: the "after drift" column of Table II and the validation of Table III.
    Drift,
}

impl Split {
    /// All splits, in manifest order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Test, Split::Drift];

    /// Directory and manifest name.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
            Split::Drift => "drift",
        }
    }

    fn stream(self) -> u64 {
        self as u64
    }
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetConfig {
    /// Seed of every random choice.
    pub seed: u64,
    /// Sequences per split.
    pub counts: [usize; 3],
    /// Samples per sequence.
    pub samples: usize,
    /// The excitation protocol.
    pub excitation: Excitation,
    /// Plant state at t = 0 of every sequence.
    pub initial_state: State,
    /// Plant of the training and test splits.
    pub nominal: Parameters,
    /// Plant of the drift split.
    pub drifted: Parameters,
}

impl DatasetConfig {
    /// The paper's sets for a seed.
    pub fn paper(seed: u64) -> Self {
        Self {
            seed,
            counts: [100, 36, 35],
            samples: 1000,
            excitation: Excitation::paper(),
            initial_state: plant::DEFAULT_INITIAL_STATE,
            nominal: Parameters::NOMINAL,
            drifted: Parameters { ka: 0.326, ..Parameters::NOMINAL },
        }
    }
}

/// One split's entry in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SplitManifest {
    /// Which split.
    pub split: Split,
    /// Its plant parameters.
    pub parameters: Parameters,
    /// Sequence files, relative to the dataset directory, in order.
    pub files: Vec<String>,
}

/// `dataset.json`: everything needed to know what a dataset is and to reproduce it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DatasetManifest {
    /// [`DATASET_FORMAT_VERSION`].
    pub format_version: u32,
    /// Seed the sequences were drawn with (`lifelong dataset --seed`).
    pub seed: u64,
    /// Sampling time [s].
    pub tau: f64,
    /// Samples per sequence.
    pub samples_per_sequence: usize,
    /// Samples discarded before the error measure (10 s).
    pub washout_samples: usize,
    /// Input names, in column order.
    pub inputs: Vec<String>,
    /// Output names, in column order.
    pub outputs: Vec<String>,
    /// Plant state at t = 0 of every sequence.
    pub initial_state: State,
    /// The excitation protocol.
    pub excitation: Excitation,
    /// The splits, with their plants and files.
    pub splits: Vec<SplitManifest>,
    /// Normalisation: inputs by the excitation ranges, outputs by the training set's extremes.
    pub normalisation: Normalisation,
}

impl DatasetManifest {
    /// The entry of one split.
    pub fn split(&self, split: Split) -> Option<&SplitManifest> {
        self.splits.iter().find(|s| s.split == split)
    }
}

/// A generated dataset, in memory.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// Its manifest.
    pub manifest: DatasetManifest,
    /// Sequences of each split, in [`Split::ALL`] order.
    pub sequences: [Vec<Sequence>; 3],
}

/// Draws and simulates every sequence. Each sequence has its own random stream (seed, split,
/// index), so a split's sequences do not change when another split's count does.
pub fn generate_dataset(config: &DatasetConfig) -> Dataset {
    let sequences = Split::ALL.map(|split| {
        let base = if split == Split::Drift { config.drifted } else { config.nominal };
        let plant = Plant { base, drift: plant::DriftSchedule::none() };
        (0..config.counts[split as usize])
            .map(|i| {
                let mut rng = Rng::for_stream(config.seed, &[split.stream(), i as u64]);
                let inputs = config.excitation.generate(&mut rng, config.samples);
                let outputs = plant::simulate(&plant, &config.initial_state, &inputs);
                Sequence { inputs, outputs }
            })
            .collect::<Vec<_>>()
    });
    let normalisation =
        Normalisation::fit(config.excitation.input_min, config.excitation.input_max, &sequences[0]);
    let splits = Split::ALL
        .iter()
        .map(|&split| SplitManifest {
            split,
            parameters: if split == Split::Drift { config.drifted } else { config.nominal },
            files: (0..config.counts[split as usize]).map(|i| sequence_file(split, i)).collect(),
        })
        .collect();
    let manifest = DatasetManifest {
        format_version: DATASET_FORMAT_VERSION,
        seed: config.seed,
        tau: TAU,
        samples_per_sequence: config.samples,
        washout_samples: WASHOUT_SAMPLES,
        inputs: INPUT_NAMES.iter().map(|s| s.to_string()).collect(),
        outputs: OUTPUT_NAMES.iter().map(|s| s.to_string()).collect(),
        initial_state: config.initial_state,
        excitation: config.excitation.clone(),
        splits,
        normalisation,
    };
    Dataset { manifest, sequences }
}

/// Path of sequence `index` of `split`, relative to the dataset directory.
pub fn sequence_file(split: Split, index: usize) -> String {
    format!("{}/{}_{index:03}.csv", split.name(), split.name())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(seed: u64) -> DatasetConfig {
        DatasetConfig { counts: [3, 2, 2], samples: 150, ..DatasetConfig::paper(seed) }
    }

    #[test]
    fn same_seed_same_data_other_seed_other_data() {
        let a = generate_dataset(&small(1));
        let b = generate_dataset(&small(1));
        let c = generate_dataset(&small(2));
        assert_eq!(a.sequences, b.sequences);
        assert_eq!(a.manifest, b.manifest);
        assert_ne!(a.sequences[0][0], c.sequences[0][0]);
        assert_ne!(a.sequences[0][0], a.sequences[0][1]);
    }

    #[test]
    fn drift_split_uses_the_drifted_plant_and_normalisation_the_training_set() {
        let d = generate_dataset(&small(1));
        assert_eq!(d.manifest.split(Split::Drift).unwrap().parameters.ka, 0.326);
        assert_eq!(d.manifest.split(Split::Test).unwrap().parameters.ka, 0.336);
        let n = &d.manifest.normalisation;
        for y in d.sequences[0].iter().flat_map(|s| &s.outputs) {
            assert!(n.output(y).iter().all(|z| (-1.0..=1.0).contains(z)));
        }
        assert_eq!(d.manifest.split(Split::Train).unwrap().files[2], "train/train_002.csv");
    }

    #[test]
    fn drifted_plant_differs_from_nominal_on_the_same_inputs() {
        let d = generate_dataset(&small(1));
        let seq = &d.sequences[0][0];
        let drifted = Plant { base: Parameters { ka: 0.326, ..Parameters::NOMINAL }, ..Plant::default() };
        let y = plant::simulate(&drifted, &d.manifest.initial_state, &seq.inputs);
        // Slower A -> B conversion leaves more A in reactor 2.
        assert!(y[149][1] > seq.outputs[149][1]);
    }
}
