//! Data: the excitation protocol, sequence files, datasets, normalisation, measurement noise and
//! the error measure every table uses.

mod dataset;
mod error_measure;
mod excitation;
mod noise;
mod normalisation;
mod sequence;

pub use dataset::{
    generate_dataset, sequence_file, Dataset, DatasetConfig, DatasetManifest, ManifestError, Split,
    SplitManifest, DATASET_FORMAT_VERSION,
};
pub use error_measure::{mean_over_sequences, sequence_mse, OutputErrors, WASHOUT_SAMPLES};
pub use excitation::Excitation;
pub use noise::add_measurement_noise;
pub use normalisation::Normalisation;
pub use sequence::{
    parse_sequence, write_sequence, Sequence, SequenceError, SequenceErrorKind, TIME_TOLERANCE,
};
