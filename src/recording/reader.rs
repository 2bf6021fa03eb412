//! Reading a recording, finished or not.

use super::RecordingError;
use mcap::read::Options;
use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
use std::collections::BTreeMap;
use std::io::Read;

/// One recorded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedMessage {
    /// The key expression it was received on.
    pub topic: String,
    /// Sequence number within its channel.
    pub sequence: u32,
    /// Log time [ns since the UNIX epoch].
    pub log_time: u64,
    /// Publish time [ns since the UNIX epoch].
    pub publish_time: u64,
    /// The payload.
    pub data: Vec<u8>,
}

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSummary {
    /// Its topic.
    pub topic: String,
    /// Message encoding (`json`).
    pub message_encoding: String,
    /// Schema name and encoding, if it has one.
    pub schema: Option<(String, String)>,
    /// Messages on it.
    pub messages: u64,
    /// First and last log times (ns).
    pub first_log_time: u64,
    /// Last log time (ns).
    pub last_log_time: u64,
}

/// What `lifelong inspect` prints.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingSummary {
    /// Channels, by topic.
    pub channels: Vec<ChannelSummary>,
    /// Messages in all.
    pub messages: u64,
    /// First and last log times (ns); none for an empty recording.
    pub span: Option<(u64, u64)>,
    /// True when the file was finished (summary and footer written).
    pub finished: bool,
    /// The reason reading stopped early, for a file that was cut off.
    pub damage: Option<String>,
    /// Metadata records, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// Largest record read (bytes): far more than the largest message (a weights payload,
/// `messages::MAX_WEIGHTS_BYTES`, 16 MiB) or a chunk's record. The MCAP reader allocates the
/// length a record inside a chunk claims before it decompresses the record, so without this
/// bound a corrupt length (one flipped bit of a 64-bit field) aborts the process on a failed
/// allocation instead of being reported as damage.
const MAX_RECORD_BYTES: usize = 64 << 20;

/// A whole recording in memory: every message in file order.
#[derive(Debug, Clone)]
pub struct Recording {
    messages: Vec<RecordedMessage>,
    channels: BTreeMap<String, (String, Option<(String, String)>)>,
    finished: bool,
    damage: Option<String>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl Recording {
    /// Reads a recording from its bytes. A file that was never finished (the process was
    /// killed) is read up to its last complete chunk: what was flushed is recovered.
    ///
    /// # Errors
    /// [`RecordingError::NotMcap`] if the bytes do not start with the MCAP magic.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, RecordingError> {
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(RecordingError::NotMcap("the file does not start with the MCAP magic".into()));
        }
        let finished = bytes.len() >= 2 * mcap::MAGIC.len()
            && bytes.ends_with(mcap::MAGIC)
            && mcap::read::footer(bytes).is_ok();
        let mut messages = Vec::new();
        let mut channels = BTreeMap::new();
        let mut damage = None;
        let mut reader = MessageReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_end_magic(true)
                .with_validate_chunk_crcs(false)
                .with_record_length_limit(MAX_RECORD_BYTES),
        );
        let mut rest = bytes;
        while let Some(event) = reader.next_event() {
            match event {
                Ok(MessageReadEvent::ReadRequest(need)) => {
                    // All of the rest at most; none left tells the reader the file ends.
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                Ok(MessageReadEvent::Message(m)) => {
                    channels.entry(m.channel.topic.clone()).or_insert_with(|| {
                        let schema = m.channel.schema.as_ref().map(|s| (s.name.clone(), s.encoding.clone()));
                        (m.channel.message_encoding.clone(), schema)
                    });
                    messages.push(RecordedMessage {
                        topic: m.channel.topic.clone(),
                        sequence: m.sequence,
                        log_time: m.log_time,
                        publish_time: m.publish_time,
                        data: m.data.into_owned(),
                    });
                }
                Err(e) => {
                    damage = Some(e.to_string());
                    break;
                }
            }
        }
        Ok(Self {
            messages,
            channels,
            finished: finished && damage.is_none(),
            damage,
            metadata: read_metadata(bytes),
        })
    }

    /// Reads a recording from a reader.
    ///
    /// # Errors
    /// As [`Recording::from_bytes`], and [`RecordingError::Io`].
    pub fn from_reader(mut r: impl Read) -> Result<Self, RecordingError> {
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes)?;
        Self::from_bytes(&bytes)
    }

    /// Every message, in file order.
    pub fn messages(&self) -> &[RecordedMessage] {
        &self.messages
    }

    /// The messages of one topic, in file order.
    pub fn on_topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a RecordedMessage> + 'a {
        self.messages.iter().filter(move |m| m.topic == topic)
    }

    /// Channels, counts and time span.
    pub fn summary(&self) -> RecordingSummary {
        let mut per_topic: BTreeMap<&str, (u64, u64, u64)> = BTreeMap::new();
        for m in &self.messages {
            let e = per_topic.entry(&m.topic).or_insert((0, u64::MAX, 0));
            e.0 += 1;
            e.1 = e.1.min(m.log_time);
            e.2 = e.2.max(m.log_time);
        }
        let channels = self
            .channels
            .iter()
            .map(|(topic, (encoding, schema))| {
                let (n, first, last) = per_topic.get(topic.as_str()).copied().unwrap_or((0, 0, 0));
                ChannelSummary {
                    topic: topic.clone(),
                    message_encoding: encoding.clone(),
                    schema: schema.clone(),
                    messages: n,
                    first_log_time: first,
                    last_log_time: last,
                }
            })
            .collect();
        let span =
            self.messages.iter().map(|m| m.log_time).fold(None, |acc: Option<(u64, u64)>, t| {
                Some(acc.map_or((t, t), |(a, b)| (a.min(t), b.max(t))))
            });
        RecordingSummary {
            channels,
            messages: self.messages.len() as u64,
            span,
            finished: self.finished,
            damage: self.damage.clone(),
            metadata: self.metadata.clone(),
        }
    }
}

/// Metadata records found by a linear scan (works without a summary section).
fn read_metadata(bytes: &[u8]) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut found = BTreeMap::new();
    let Ok(reader) = mcap::read::LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into()) else {
        return found;
    };
    for record in reader {
        match record {
            Ok(mcap::records::Record::Metadata(m)) => {
                found.insert(m.name, m.metadata);
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    found
}
