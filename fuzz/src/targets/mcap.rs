//! A recording read back, as `lifelong inspect`, the replay service and the import read one:
//! [`Recording::from_bytes`], then the io samples imported by [`parse_recording`]. A recording
//! that reads must count its messages consistently, and what it imports must hold as a CSV
//! log's import does.

use super::csv::segments_hold;
use super::sim::run;
use super::{ensure, Target, Verdict};
use crate::mutate::Format;
use lifelong::data::parse_recording;
use lifelong::messages::encode;
use lifelong::plant::System;
use lifelong::recording::{Recording, RecordingWriter};
use lifelong::signals::Signals;
use lifelong::topics::{io_key, truth_key, PlantId};
use std::collections::BTreeMap;
use std::io::Cursor;

/// The recording decoder, with the plant and signals it imports.
pub struct McapRecording {
    plant: PlantId,
    signals: Signals,
}

impl McapRecording {
    /// The decoder for reactor 2's recordings.
    pub fn new() -> Self {
        Self { plant: PlantId::default(), signals: Signals::reactor2() }
    }

    /// `(topic, log time [ns], payload)` of `samples` io samples and their truth.
    fn messages(&self, samples: usize) -> Vec<(String, u64, Vec<u8>)> {
        let mut out = Vec::new();
        for (io, truth) in run(System::Reactor2, samples) {
            let ns = (io.t * 1e9) as u64;
            out.push((io_key(&self.plant), ns, encode(&io).expect("a simulated sample encodes")));
            out.push((truth_key(&self.plant), ns + 1, encode(&truth).expect("a truth encodes")));
        }
        out
    }

    /// A recording written by the recorder's writer (zstd chunks, schemas, metadata).
    fn written(&self, samples: usize, extra_topic: bool) -> Vec<u8> {
        let extra = BTreeMap::from([("recorder".to_string(), "lifelong-fuzz".to_string())]);
        let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), &extra).expect("a recording starts");
        for (topic, ns, payload) in self.messages(samples) {
            writer.write(&topic, ns, ns, &payload).expect("a message is written");
        }
        if extra_topic {
            writer.write("other/binary", 5, 5, &[0, 159, 146, 150]).expect("a message is written");
        }
        writer.finish().expect("a recording finishes").into_inner()
    }

    /// A recording of another writer: uncompressed, without schemas, in chunks or not, so that
    /// mutations reach the message records themselves.
    fn uncompressed(&self, samples: usize, chunks: bool) -> Vec<u8> {
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .use_chunks(chunks)
            .profile("")
            .create(Cursor::new(Vec::new()))
            .expect("an MCAP writer starts");
        let mut channels = BTreeMap::new();
        for (k, (topic, ns, payload)) in self.messages(samples).into_iter().enumerate() {
            let channel = match channels.get(&topic) {
                Some(&id) => id,
                None => {
                    let id =
                        writer.add_channel(0, &topic, "json", &BTreeMap::new()).expect("a channel is added");
                    channels.insert(topic.clone(), id);
                    id
                }
            };
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: k as u32,
                log_time: ns,
                publish_time: ns,
            };
            writer.write_to_known_channel(&header, &payload).expect("a message is written");
        }
        writer.finish().expect("a recording finishes");
        writer.into_inner().into_inner()
    }
}

impl Target for McapRecording {
    fn name(&self) -> &'static str {
        "mcap"
    }

    fn format(&self) -> Format {
        Format::Mcap
    }

    fn corpus(&self) -> Vec<Vec<u8>> {
        vec![
            self.written(12, false),
            self.written(3, true),
            self.uncompressed(6, false),
            self.uncompressed(2, true),
        ]
    }

    fn check(&self, input: &[u8]) -> Verdict {
        match Recording::from_bytes(input) {
            Err(_) => Verdict::Refused,
            Ok(recording) => Verdict::from_invariants(self.invariants(&recording)),
        }
    }
}

impl McapRecording {
    fn invariants(&self, recording: &Recording) -> Result<(), String> {
        let summary = recording.summary();
        let on_channels: u64 = summary.channels.iter().map(|c| c.messages).sum();
        ensure(
            summary.messages == recording.messages().len() as u64 && on_channels == summary.messages,
            || format!("{} messages, {} on the channels", summary.messages, on_channels),
        )?;
        ensure(!(summary.finished && summary.damage.is_some()), || "finished and damaged at once".into())?;
        match parse_recording("fuzz.mcap", recording, &self.plant, &self.signals) {
            Err(_) => Ok(()),
            Ok(segments) => segments_hold(&segments, &self.signals),
        }
    }
}
