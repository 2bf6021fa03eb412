//! The benchmark data sets: 100 training and 36 test sequences of the nominal plant, 35
//! drift-validation sequences of the drifted plant (kA = 0.326 for reactor 2, as the paper;
//! k1 = 2.83 for the quadruple tank), 1000 samples each, and the manifest that says how they
//! were made and how to normalise them.

use super::{Excitation, Normalisation, Sequence, WASHOUT_SAMPLES};
use crate::plant::{DriftSchedule, PlantParameters, System};
use crate::rng::Rng;
use crate::signals::Signals;
use rayon::prelude::*;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Version of the manifest format; bumped on any incompatible change. Version 2 carries the
/// signal description; a version 1 manifest is reactor 2's.
pub const DATASET_FORMAT_VERSION: u32 = 2;

/// The parts of a dataset: the three a simulated one has, and the validation split an imported
/// one may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Nominal plant, used to fit the models and the output normalisation.
    Train,
    /// Nominal plant, held out: the "before drift" column of Table II.
    Test,
    /// Drifted plant: the "after drift" column of Table II and the validation of Table III.
    Drift,
    /// Held out of training for early stopping (imported data, `--validation-fraction`). Last,
    /// so that the simulated splits keep their random streams.
    Validation,
}

impl Split {
    /// Every split, in manifest order.
    pub const ALL: [Split; 4] = [Split::Train, Split::Validation, Split::Test, Split::Drift];

    /// The splits `generate_dataset` simulates, in manifest order; also the index of each in
    /// [`Dataset::sequences`].
    pub const SIMULATED: [Split; 3] = [Split::Train, Split::Test, Split::Drift];

    /// Directory and manifest name.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
            Split::Drift => "drift",
            Split::Validation => "validation",
        }
    }

    fn stream(self) -> u64 {
        self as u64
    }
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetConfig {
    /// The simulated plant.
    pub system: System,
    /// Seed of every random choice.
    pub seed: u64,
    /// Sequences per split.
    pub counts: [usize; 3],
    /// Samples per sequence.
    pub samples: usize,
    /// The excitation protocol.
    pub excitation: Excitation,
    /// Plant state at t = 0 of every sequence.
    pub initial_state: Vec<f64>,
    /// Plant of the training and test splits.
    pub nominal: PlantParameters,
    /// Plant of the drift split.
    pub drifted: PlantParameters,
}

impl DatasetConfig {
    /// The paper's sets of reactor 2 for a seed.
    pub fn paper(seed: u64) -> Self {
        Self::benchmark(System::Reactor2, seed)
    }

    /// A plant's benchmark sets for a seed: the paper's sizes, the plant's excitation, its
    /// nominal parameters, and for the drift split the end of its benchmark drift.
    pub fn benchmark(system: System, seed: u64) -> Self {
        Self {
            system,
            seed,
            counts: [100, 36, 35],
            samples: 1000,
            excitation: Excitation::benchmark(system),
            initial_state: system.default_initial_state(),
            nominal: system.nominal(),
            drifted: system.drifted(),
        }
    }
}

/// One split's entry in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SplitManifest {
    /// Which split.
    pub split: Split,
    /// Its plant's parameters, for a simulated plant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<PlantParameters>,
    /// Sequence files, relative to the dataset directory, in order.
    pub files: Vec<String>,
}

/// `dataset.json`: everything needed to know what a dataset is and to reproduce it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DatasetManifest {
    /// [`DATASET_FORMAT_VERSION`].
    pub format_version: u32,
    /// The plant's signals: names, units, ranges and τ. Absent in version 1: reactor 2's.
    #[serde(default = "Signals::reactor2")]
    pub signals: Signals,
    /// The simulated plant the data come from; absent for data imported from logs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<System>,
    /// Seed the sequences were drawn with (`lifelong dataset --seed`).
    pub seed: u64,
    /// Sampling time (s).
    pub tau: f64,
    /// Samples per sequence.
    pub samples_per_sequence: usize,
    /// Samples discarded before the error measure (10 s).
    pub washout_samples: usize,
    /// Input names, in column order.
    pub inputs: Vec<String>,
    /// Output names, in column order.
    pub outputs: Vec<String>,
    /// Plant state at t = 0 of every sequence, for a simulated plant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_state: Option<Vec<f64>>,
    /// The excitation protocol, for a simulated plant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<Excitation>,
    /// The splits, with their plants and files.
    pub splits: Vec<SplitManifest>,
    /// Normalisation: inputs by the excitation ranges, outputs by the training set's extremes.
    pub normalisation: Normalisation,
}

/// Why a manifest was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ManifestError {
    /// Not JSON, or fields missing, unknown or mistyped (line and column included).
    #[error("not a dataset manifest: {0}")]
    Format(String),
    /// Written by an incompatible version.
    #[error("format_version {0} is not supported (this version reads 1 to {DATASET_FORMAT_VERSION})")]
    Version(u32),
    /// Its parts do not agree with each other.
    #[error("{0}")]
    Inconsistent(String),
}

impl DatasetManifest {
    /// Parses and checks `dataset.json`. A version 1 manifest is reactor 2's.
    ///
    /// # Errors
    /// [`ManifestError`] naming what is wrong.
    pub fn from_json(text: &str) -> Result<Self, ManifestError> {
        #[derive(Deserialize)]
        struct Version {
            format_version: u32,
        }
        let version: Version =
            serde_json::from_str(text).map_err(|e| ManifestError::Format(e.to_string()))?;
        if !(1..=DATASET_FORMAT_VERSION).contains(&version.format_version) {
            return Err(ManifestError::Version(version.format_version));
        }
        let mut manifest: DatasetManifest =
            serde_json::from_str(text).map_err(|e| ManifestError::Format(e.to_string()))?;
        if manifest.format_version == 1 {
            manifest.system = Some(System::Reactor2);
        }
        manifest.signals =
            manifest.signals.validate().map_err(|e| ManifestError::Inconsistent(format!("signals: {e}")))?;
        let (n_u, n_y) = (manifest.signals.n_inputs(), manifest.signals.n_outputs());
        let n = &manifest.normalisation;
        if [n.input_min.len(), n.input_max.len()] != [n_u; 2]
            || [n.output_min.len(), n.output_max.len()] != [n_y; 2]
        {
            return Err(ManifestError::Inconsistent(format!(
                "the normalisation needs {n_u} input and {n_y} output ranges, as the signals have"
            )));
        }
        Ok(manifest)
    }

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
    /// Sequences of each split, in [`Split::SIMULATED`] order.
    pub sequences: [Vec<Sequence>; 3],
}

/// Draws and simulates every sequence. Each sequence has its own random stream (seed, split,
/// index), so a split's sequences do not change when another split's count does.
pub fn generate_dataset(config: &DatasetConfig) -> Dataset {
    let system = config.system;
    let sequences = Split::SIMULATED.map(|split| {
        let base = if split == Split::Drift { config.drifted } else { config.nominal };
        let plant = system.plant(base, DriftSchedule::none()).expect("no drift names no parameter");
        // Each sequence has its own random stream, so they are simulated in parallel and come
        // out the same, in order, on any number of threads.
        (0..config.counts[split as usize])
            .into_par_iter()
            .map(|i| {
                let mut rng = Rng::for_stream(config.seed, &[split.stream(), i as u64]);
                let inputs = config.excitation.generate(&mut rng, config.samples);
                let outputs = plant.simulate(&config.initial_state, &inputs);
                Sequence { inputs, outputs }
            })
            .collect::<Vec<_>>()
    });
    let normalisation = Normalisation::fit(
        config.excitation.input_min.clone(),
        config.excitation.input_max.clone(),
        &sequences[0],
    );
    let signals = system.signals();
    let splits = Split::SIMULATED
        .iter()
        .map(|&split| SplitManifest {
            split,
            parameters: Some(if split == Split::Drift { config.drifted } else { config.nominal }),
            files: (0..config.counts[split as usize]).map(|i| sequence_file(split, i)).collect(),
        })
        .collect();
    let manifest = DatasetManifest {
        format_version: DATASET_FORMAT_VERSION,
        seed: config.seed,
        tau: signals.tau,
        samples_per_sequence: config.samples,
        washout_samples: WASHOUT_SAMPLES,
        inputs: signals.input_names().iter().map(|s| s.to_string()).collect(),
        outputs: signals.output_names().iter().map(|s| s.to_string()).collect(),
        signals,
        system: Some(system),
        initial_state: Some(config.initial_state.clone()),
        excitation: Some(config.excitation.clone()),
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
        use crate::plant::NamedParameters;
        let d = generate_dataset(&small(1));
        let ka = |split| d.manifest.split(split).unwrap().parameters.unwrap().get_named("kA");
        assert_eq!((ka(Split::Drift), ka(Split::Test)), (Some(0.326), Some(0.336)));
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
        let drifted = System::Reactor2.plant(System::Reactor2.drifted(), DriftSchedule::none()).unwrap();
        let y = drifted.simulate(d.manifest.initial_state.as_ref().unwrap(), &seq.inputs);
        // Slower A -> B conversion leaves more A in reactor 2.
        assert!(y[149][1] > seq.outputs[149][1]);
    }

    #[test]
    fn the_quadruple_tank_has_its_own_signals_and_a_weaker_pump_after_the_drift() {
        let config = DatasetConfig {
            counts: [2, 1, 1],
            samples: 120,
            ..DatasetConfig::benchmark(System::Quadtank, 3)
        };
        let d = generate_dataset(&config);
        assert_eq!(d.manifest.signals.output_names(), ["h1", "h2"]);
        assert_eq!(d.manifest.tau, 2.0);
        let seq = &d.sequences[0][0];
        assert_eq!((seq.inputs[0].len(), seq.outputs[0].len()), (2, 2));
        assert!(seq.inputs.iter().flatten().all(|v| (2.0..4.0).contains(v)));
        let text = serde_json::to_string(&d.manifest).unwrap();
        assert_eq!(DatasetManifest::from_json(&text).unwrap(), d.manifest);
    }

    #[test]
    fn a_version_1_manifest_is_reactor_2_and_a_bad_one_says_why() {
        let d = generate_dataset(&small(1));
        let mut value = serde_json::to_value(&d.manifest).unwrap();
        value["format_version"] = serde_json::json!(1);
        let object = value.as_object_mut().unwrap();
        object.remove("signals");
        object.remove("system");
        let old = DatasetManifest::from_json(&value.to_string()).unwrap();
        assert_eq!((old.signals, old.system), (Signals::reactor2(), Some(System::Reactor2)));
        value["format_version"] = serde_json::json!(7);
        assert_eq!(DatasetManifest::from_json(&value.to_string()), Err(ManifestError::Version(7)));
        let mut value = serde_json::to_value(&d.manifest).unwrap();
        value["normalisation"]["output_min"].as_array_mut().unwrap().pop();
        assert!(matches!(
            DatasetManifest::from_json(&value.to_string()),
            Err(ManifestError::Inconsistent(_))
        ));
    }
}
