//! `lifelong-recorder`: records the services' messages into MCAP (zstd chunks, JSON on
//! `jsonschema` channels, log time = Zenoh timestamp), flushed every second, finished on
//! shutdown, split by size or duration.

#[path = "recorder/args.rs"]
mod args;

use anyhow::{anyhow, Context, Result};
use args::{Args, RecorderSettings};
use lifelong::messages::{decode, IoSample};
use lifelong::recording::{split_path, CountingWriter, RecordingWriter};
use lifelong::topics::{self, Service, Topic};
use services_common::shutdown::Shutdown;
use services_common::zenoh_config::{connect_count, zenoh_config, ZenohArgs};
use services_common::{exit, process, readiness, session, settings};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use zenoh::handlers::FifoChannel;

/// Default endpoints: the simulator's and the adapter's.
const CONNECT: [&str; 2] = ["tcp/127.0.0.1:7447", "tcp/127.0.0.1:7448"];
const QUEUE: usize = 65_536;

type Writer = RecordingWriter<CountingWriter<BufWriter<File>>>;

/// The open file: the writer, a handle to sync it, and its size.
struct Output {
    writer: Writer,
    sync: File,
    size: Arc<AtomicU64>,
    path: PathBuf,
}

fn create(path: &Path, keys: &[String]) -> Result<Output> {
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let sync = file.try_clone()?;
    let counting = CountingWriter::new(BufWriter::new(file));
    let size = counting.size();
    let meta = BTreeMap::from([
        ("program".to_string(), concat!("lifelong-recorder ", env!("CARGO_PKG_VERSION")).to_string()),
        ("keys".to_string(), keys.join(",")),
    ]);
    let writer = RecordingWriter::new(counting, &meta)?;
    tracing::info!("recording into {}", path.display());
    Ok(Output { writer, sync, size, path: path.to_path_buf() })
}

fn finish(out: Output) -> Result<u64> {
    let n = out.writer.messages();
    let buffered = out.writer.finish()?.into_inner();
    buffered.into_inner().map_err(|e| anyhow!("{}: {}", out.path.display(), e.error()))?;
    out.sync.sync_all()?;
    tracing::info!("finished {} ({n} messages)", out.path.display());
    Ok(n)
}

async fn run(settings: RecorderSettings, zenoh: ZenohArgs) -> Result<()> {
    let RecorderSettings { out: path, keys, policy, plant } = settings;
    let mut shutdown = Shutdown::on_signals();
    let session = session::open(zenoh_config(&zenoh, &[], &CONNECT)?).await?;
    let (tx, mut rx) = tokio::sync::mpsc::channel::<zenoh::sample::Sample>(QUEUE);
    for key in &keys {
        let sub = session
            .declare_subscriber(key.as_str())
            .with(FifoChannel::new(QUEUE))
            .await
            .map_err(|e| anyhow!("subscriber {key}: {e}"))?;
        let tx = tx.clone();
        tokio::spawn(async move {
            while let Ok(sample) = sub.recv_async().await {
                if tx.send(sample).await.is_err() {
                    break;
                }
            }
        });
    }
    drop(tx);
    // The token tells a waiting simulator that every publisher named is heard.
    readiness::wait_connected(&session, connect_count(&zenoh, &CONNECT), Duration::from_secs(10)).await;
    let token = session
        .liveliness()
        .declare_token(topics::liveliness_key(&plant, Service::Recorder))
        .await
        .map_err(|e| anyhow!("liveliness token: {e}"))?;
    let mut index = 0;
    let mut out = create(&split_path(&path, index, policy.splits()), &keys)?;
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut last_io_seq: HashMap<String, u64> = HashMap::new();
    let mut missing_io = 0u64;
    let mut flush = tokio::time::interval(Duration::from_millis(500));
    let mut record = |out: &mut Output, index: &mut usize, sample: zenoh::sample::Sample| -> Result<()> {
        let key = sample.key_expr().as_str().to_string();
        let payload = sample.payload().to_bytes();
        let log_time = session::log_time_ns(&sample);
        if matches!(Topic::parse(&key), Some((_, Topic::Io))) {
            if let Ok(io) = decode::<IoSample>(&payload) {
                if let Some(last) = last_io_seq.insert(key.clone(), io.seq) {
                    missing_io += io.seq.saturating_sub(last + 1);
                }
            }
        }
        if policy.should_split(out.size.load(Ordering::Relaxed), out.writer.first_log_time(), log_time) {
            *index += 1;
            let next = create(&split_path(&path, *index, true), &keys)?;
            finish(std::mem::replace(out, next))?;
        }
        out.writer.write(&key, log_time, log_time, &payload)?;
        *counts.entry(key).or_insert(0) += 1;
        Ok(())
    };
    loop {
        tokio::select! {
            biased;
            () = shutdown.wait() => break,
            sample = rx.recv() => match sample {
                Some(sample) => record(&mut out, &mut index, sample)?,
                None => break,
            },
            _ = flush.tick() => {
                out.writer.flush()?;
                out.sync.sync_data()?;
            }
        }
    }
    // What already arrived is kept.
    while let Ok(sample) = rx.try_recv() {
        record(&mut out, &mut index, sample)?;
    }
    finish(out)?;
    for (key, n) in &counts {
        tracing::info!("{key}: {n} messages");
    }
    if missing_io > 0 {
        tracing::warn!("{missing_io} io samples missing (gaps in seq)");
    }
    drop(token);
    session::close(session).await;
    Ok(())
}

fn main() -> ExitCode {
    process::start();
    match settings::from_command_line::<Args>() {
        Ok((args, settings)) => process::serve(run(settings, args.common.zenoh)),
        Err(e) => exit::refused(&e),
    }
}
