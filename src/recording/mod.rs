//! MCAP recordings of the services' messages, readable by Foxglove and the Python `mcap`
//! package: zstd chunks, one channel per key expression, JSON messages on `jsonschema`
//! channels with the schemas of `schemas/`, log time = the sample's Zenoh timestamp in
//! nanoseconds since the UNIX epoch.
//!
//! # Layout
//! * `writer`: [`RecordingWriter`] over any `Write + Seek` (a file, or a `Cursor` in tests).
//! * `reader`: [`Recording`], every message of a file, also of one that was never finished.
//! * `split`: [`SplitPolicy`], when to start a new file (rosbag2's `--max-size`,
//!   `--max-duration`), and the split files' names.
//!
//! A writer that is flushed every second loses at most the last second when the process is
//! killed: the reader recovers everything up to the last flush.

mod reader;
mod split;
mod writer;

pub use reader::{ChannelSummary, RecordedMessage, Recording, RecordingSummary};
pub use split::{split_path, CountingWriter, SplitPolicy};
pub use writer::RecordingWriter;

/// Version of the recording layout (channels, metadata); bumped on an incompatible change.
pub const RECORDING_FORMAT_VERSION: u16 = 1;
/// Oldest layout this build reads.
pub const MIN_SUPPORTED_RECORDING_FORMAT_VERSION: u16 = 1;
const _: () = assert!(RECORDING_FORMAT_VERSION >= MIN_SUPPORTED_RECORDING_FORMAT_VERSION);

/// Name of the metadata record every recording starts with.
pub const METADATA_NAME: &str = "lifelong";

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// The MCAP library refused (I/O, a corrupt record, too many channels).
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    /// Reading the input failed.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
    /// Not an MCAP file.
    #[error("not an MCAP file: {0}")]
    NotMcap(String),
}

#[cfg(test)]
mod tests;
