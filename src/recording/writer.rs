//! Writing a recording.

use super::{RecordingError, METADATA_NAME, RECORDING_FORMAT_VERSION};
use crate::topics::Topic;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

/// Uncompressed size at which a chunk is closed (a flush closes it earlier).
const CHUNK_SIZE: u64 = 1 << 20;

/// An MCAP writer that knows the services' topics: the first message of a key adds its
/// channel, with the topic's JSON Schema for known keys and no schema for others.
pub struct RecordingWriter<W: Write + Seek> {
    writer: Writer<W>,
    channels: HashMap<String, u16>,
    sequences: HashMap<u16, u32>,
    messages: u64,
    first_log_time: Option<u64>,
    last_log_time: Option<u64>,
}

impl<W: Write + Seek> std::fmt::Debug for RecordingWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingWriter").field("messages", &self.messages).finish_non_exhaustive()
    }
}

impl<W: Write + Seek> RecordingWriter<W> {
    /// Starts a recording on `w`, with a metadata record naming the format and `extra` entries
    /// (what was recorded, by which program).
    ///
    /// # Errors
    /// [`RecordingError::Mcap`] if the header cannot be written.
    pub fn new(w: W, extra: &BTreeMap<String, String>) -> Result<Self, RecordingError> {
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .profile("")
            .library(concat!("lifelong ", env!("CARGO_PKG_VERSION")))
            .create(w)?;
        let mut metadata = extra.clone();
        metadata.insert("recording_format_version".into(), RECORDING_FORMAT_VERSION.to_string());
        metadata.insert("protocol_version".into(), crate::messages::PROTOCOL_VERSION.to_string());
        writer.write_metadata(&Metadata { name: METADATA_NAME.into(), metadata })?;
        Ok(Self {
            writer,
            channels: HashMap::new(),
            sequences: HashMap::new(),
            messages: 0,
            first_log_time: None,
            last_log_time: None,
        })
    }

    fn channel(&mut self, topic: &str, payload: &[u8]) -> Result<u16, RecordingError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let no_metadata = BTreeMap::new();
        let id = match Topic::parse(topic) {
            Some((_, known)) => {
                let schema = crate::schemas::render(&known.schema());
                let schema_id =
                    self.writer.add_schema(known.schema_name(), "jsonschema", schema.as_bytes())?;
                self.writer.add_channel(schema_id, topic, "json", &no_metadata)?
            }
            None => {
                let encoding = if serde_json::from_slice::<serde_json::Value>(payload).is_ok() {
                    "json"
                } else {
                    "application/octet-stream"
                };
                self.writer.add_channel(0, topic, encoding, &no_metadata)?
            }
        };
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    /// Appends one message received on key `topic`.
    ///
    /// # Errors
    /// [`RecordingError::Mcap`] on a write failure.
    pub fn write(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        payload: &[u8],
    ) -> Result<(), RecordingError> {
        let channel_id = self.channel(topic, payload)?;
        let sequence = self.sequences.entry(channel_id).or_insert(0);
        let header = MessageHeader {
            channel_id,
            sequence: *sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        *sequence = sequence.wrapping_add(1);
        self.writer.write_to_known_channel(&header, payload)?;
        self.messages += 1;
        self.first_log_time = Some(self.first_log_time.map_or(log_time_ns, |t| t.min(log_time_ns)));
        self.last_log_time = Some(self.last_log_time.map_or(log_time_ns, |t| t.max(log_time_ns)));
        Ok(())
    }

    /// Ends the current chunk and flushes the output: everything written so far survives a
    /// crash.
    ///
    /// # Errors
    /// [`RecordingError::Mcap`] on a write failure.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.writer.flush()?;
        Ok(())
    }

    /// Messages written.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Earliest log time written (ns).
    pub fn first_log_time(&self) -> Option<u64> {
        self.first_log_time
    }

    /// Latest log time written (ns).
    pub fn last_log_time(&self) -> Option<u64> {
        self.last_log_time
    }

    /// Writes the summary and the footer and returns the output.
    ///
    /// # Errors
    /// [`RecordingError::Mcap`] on a write failure.
    pub fn finish(mut self) -> Result<W, RecordingError> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}
