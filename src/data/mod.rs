//! Data: the excitation protocol, sequence files, datasets (simulated or imported from logs), normalisation, measurement noise and
//! the error measure every table uses.

mod dataset;
mod error_measure;
mod excitation;
mod import;
mod noise;
mod normalisation;
mod sequence;

pub use dataset::{
    generate_dataset, sequence_file, Dataset, DatasetConfig, DatasetManifest, ManifestError, Split,
    SplitManifest, DATASET_FORMAT_VERSION,
};
pub use error_measure::{mean_over_sequences, sequence_mse, OutputErrors, WASHOUT_SAMPLES};
pub use excitation::Excitation;
pub use import::{
    build_dataset, cut_segments, parse_csv_log, parse_recording, step_tolerance, ImportConfig, ImportError,
    ImportErrorKind, ImportedDataset, Location, Segments,
};
pub use noise::add_measurement_noise;
pub use normalisation::Normalisation;
pub use sequence::{
    parse_sequence, write_sequence, Sequence, SequenceError, SequenceErrorKind, TIME_TOLERANCE,
};
