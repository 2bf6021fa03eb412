//! `lifelong inspect`: what a recording holds: channels, message counts, time span, whether
//! it was finished.

use anyhow::{Context, Result};
use clap::Args;
use lifelong::recording::Recording;
use std::path::PathBuf;

/// Print a recording's channels, message counts and time span.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The MCAP file.
    #[arg(value_name = "FILE.mcap")]
    recording: PathBuf,
}

fn seconds(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

pub fn run(args: InspectArgs) -> Result<()> {
    let bytes = std::fs::read(&args.recording)
        .with_context(|| format!("cannot read {}", args.recording.display()))?;
    let recording = Recording::from_bytes(&bytes).with_context(|| format!("{}", args.recording.display()))?;
    let s = recording.summary();
    println!("file:     {} ({} bytes)", args.recording.display(), bytes.len());
    match (&s.finished, &s.damage) {
        (true, _) => println!("state:    finished"),
        (false, None) => {
            println!("state:    not finished (no summary): every message up to the last flush is read")
        }
        (false, Some(why)) => println!("state:    cut off ({why}); messages before it are read"),
    }
    for (name, entries) in &s.metadata {
        let text: Vec<String> = entries.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!("metadata: {name}: {}", text.join(", "));
    }
    match s.span {
        Some((first, last)) => println!(
            "span:     {:.3} s, from {:.3} to {:.3} (s since the UNIX epoch)",
            seconds(last - first),
            seconds(first),
            seconds(last)
        ),
        None => println!("span:     empty"),
    }
    println!("messages: {}", s.messages);
    println!();
    println!("| topic | schema | encoding | messages | span [s] | rate [1/s] |");
    println!("| --- | --- | --- | ---: | ---: | ---: |");
    for c in &s.channels {
        let span = seconds(c.last_log_time.saturating_sub(c.first_log_time));
        let rate = if span > 0.0 {
            format!("{:.1}", (c.messages.saturating_sub(1)) as f64 / span)
        } else {
            "-".into()
        };
        let schema = c.schema.as_ref().map_or("-".to_string(), |(name, enc)| format!("{name} ({enc})"));
        println!("| {} | {schema} | {} | {} | {span:.3} | {rate} |", c.topic, c.message_encoding, c.messages);
    }
    Ok(())
}
