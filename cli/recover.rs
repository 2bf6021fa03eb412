//! `lifelong recover`: rewrites a recording that was never finished (the recorder was killed)
//! into a finished one, keeping every message that was flushed.

use crate::files::write_atomic;
use anyhow::{Context, Result};
use clap::Args;
use lifelong::recording::{Recording, RecordingWriter};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;

/// Write a finished copy of a recording that was cut off.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The damaged MCAP file.
    #[arg(value_name = "FILE.mcap")]
    recording: PathBuf,
    /// Where to write the finished copy.
    #[arg(long, value_name = "FILE.mcap")]
    out: PathBuf,
}

pub fn run(args: RecoverArgs) -> Result<()> {
    let bytes = std::fs::read(&args.recording)
        .with_context(|| format!("cannot read {}", args.recording.display()))?;
    let recording = Recording::from_bytes(&bytes).with_context(|| format!("{}", args.recording.display()))?;
    let summary = recording.summary();
    let mut meta = summary.metadata.get(lifelong::recording::METADATA_NAME).cloned().unwrap_or_default();
    meta.insert("recovered_from".into(), args.recording.display().to_string());
    meta.retain(|k, _| k != "recording_format_version" && k != "protocol_version");
    let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), &BTreeMap::from_iter(meta))?;
    for m in recording.messages() {
        writer.write(&m.topic, m.log_time, m.publish_time, &m.data)?;
    }
    let out = writer.finish()?.into_inner();
    write_atomic(&args.out, &out)?;
    eprintln!(
        "wrote {} with {} messages{}",
        args.out.display(),
        summary.messages,
        if summary.finished { " (the input was already finished)" } else { "" }
    );
    Ok(())
}
