//! Section 2: how many io samples per second the recording writer takes (zstd chunks, the
//! recorder's flush every 0.5 s with a data sync, the final summary), and the same through
//! Zenoh into the `lifelong-recorder` process. Both files are read back and must hold every
//! message: a fast writer that drops messages would be no figure at all.

use super::procs::{endpoint, free_port, peer_config, spawn_service, WorkDir};
use super::stats::{bar, print_table};
use super::Sizes;
use anyhow::{anyhow, bail, Context, Result};
use lifelong::messages::{encode, IoSample};
use lifelong::recording::{CountingWriter, Recording, RecordingWriter};
use lifelong::scenario::Scenario;
use lifelong::service::SimCore;
use lifelong::topics::{self, PlantId};
use serde::Serialize;
use services_common::readiness::wait_for_subscribers;
use services_common::session::{close, open};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;

/// Distinct payloads the in-process writer cycles through (more than a chunk holds, so zstd
/// sees no repetition inside a chunk).
const DISTINCT_PAYLOADS: usize = 10_000;
/// The recorder service's flush period, imitated by the in-process writer.
const FLUSH_EVERY: Duration = Duration::from_millis(500);
/// Plant id of the messages sent to the recorder service.
const PLANT: &str = "bench-recorder";
/// How often the recorder's file is read while it records.
const POLL_EVERY: Duration = Duration::from_millis(100);

#[derive(Debug, Clone, Serialize)]
pub struct RecorderFigures {
    /// Mean JSON payload of one io sample [bytes].
    pub payload_bytes_mean: f64,
    /// The writer in this process.
    pub in_process: InProcess,
    /// Through Zenoh into `lifelong-recorder`.
    pub zenoh: ThroughZenoh,
}

#[derive(Debug, Clone, Serialize)]
pub struct InProcess {
    pub messages: u64,
    /// Writing, flushing and finishing, to the file synced.
    pub seconds: f64,
    pub msgs_per_s: f64,
    pub file_bytes: u64,
    /// Bytes on disk per message, after zstd.
    pub bytes_per_message: f64,
    /// Messages the finished file holds.
    pub read_back: u64,
    pub read_back_msgs_per_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ThroughZenoh {
    pub messages: u64,
    /// The publisher's rate: puts with congestion control Block, loopback.
    pub publish_msgs_per_s: f64,
    /// From the first put until the file holds every message, as seen by reading it every
    /// 0.1 s while the recorder flushes every 0.5 s: a lower bound on the recorder's rate.
    pub recorded_msgs_per_s: f64,
    /// io messages in the finished file.
    pub read_back: u64,
}

pub fn run(sizes: &Sizes, bin_dir: &Path) -> Result<RecorderFigures> {
    let work = WorkDir::new("recorder")?;
    let plant = PlantId::new(PLANT)?;
    let key = topics::io_key(&plant);
    let samples: Vec<IoSample> = plant_samples(DISTINCT_PAYLOADS.max(sizes.zenoh_messages as usize));
    let payloads: Vec<Vec<u8>> = samples
        .iter()
        .take(DISTINCT_PAYLOADS)
        .map(encode)
        .collect::<Result<_, _>>()
        .context("encoding io samples")?;
    let payload_bytes_mean = payloads.iter().map(Vec::len).sum::<usize>() as f64 / payloads.len() as f64;
    eprintln!(
        "recorder: {} messages in process, {} through Zenoh",
        sizes.recorder_messages, sizes.zenoh_messages
    );
    let in_process =
        write_in_process(&work.path().join("in-process.mcap"), &key, &payloads, sizes.recorder_messages)?;
    let payloads: Vec<Vec<u8>> = samples
        .iter()
        .take(sizes.zenoh_messages as usize)
        .map(encode)
        .collect::<Result<_, _>>()
        .context("encoding io samples")?;
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let zenoh = through_zenoh(&runtime, bin_dir, work.path(), &plant, payloads)?;
    let figures = RecorderFigures { payload_bytes_mean, in_process, zenoh };
    print(&figures);
    Ok(figures)
}

/// The first `n` io samples of the paper's drift scenario run long enough, with seq and t.
fn plant_samples(n: usize) -> Vec<IoSample> {
    let scenario = Scenario { duration_s: (n as f64 / 10.0).max(1.0) + 1.0, ..Scenario::paper() };
    SimCore::new(&scenario).map(|(io, _)| io).take(n).collect()
}

fn write_in_process(path: &Path, key: &str, payloads: &[Vec<u8>], messages: u64) -> Result<InProcess> {
    let progress = bar(messages, "recorder");
    let clock = Instant::now();
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let sync = file.try_clone()?;
    let meta = BTreeMap::from([("program".to_string(), "lifelong bench".to_string())]);
    let mut writer = RecordingWriter::new(CountingWriter::new(BufWriter::new(file)), &meta)?;
    let mut last_flush = Instant::now();
    for i in 0..messages {
        let log_time = 1_700_000_000_000_000_000 + i * 100_000_000;
        writer.write(key, log_time, log_time, &payloads[i as usize % payloads.len()])?;
        if i % 1024 == 0 {
            progress.set_position(i);
            if last_flush.elapsed() >= FLUSH_EVERY {
                writer.flush()?;
                sync.sync_data()?;
                last_flush = Instant::now();
            }
        }
    }
    let buffered = writer.finish()?.into_inner();
    buffered.into_inner().map_err(|e| anyhow!("{}: {}", path.display(), e.error()))?;
    sync.sync_all()?;
    let seconds = clock.elapsed().as_secs_f64();
    progress.finish_and_clear();
    let file_bytes = std::fs::metadata(path)?.len();
    let clock = Instant::now();
    let recording = read(path)?;
    let read_back = recording.on_topic(key).count() as u64;
    let read_seconds = clock.elapsed().as_secs_f64();
    if read_back != messages || !recording.summary().finished {
        bail!(
            "{} holds {read_back} of the {messages} messages written (finished: {})",
            path.display(),
            recording.summary().finished
        );
    }
    Ok(InProcess {
        messages,
        seconds,
        msgs_per_s: messages as f64 / seconds,
        file_bytes,
        bytes_per_message: file_bytes as f64 / messages as f64,
        read_back,
        read_back_msgs_per_s: read_back as f64 / read_seconds,
    })
}

fn read(path: &Path) -> Result<Recording> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    Recording::from_bytes(&bytes).with_context(|| format!("{}: not a recording", path.display()))
}

/// Messages in a file being written: what its flushed chunks hold.
fn messages_so_far(path: &Path) -> u64 {
    let Ok(bytes) = std::fs::read(path) else { return 0 };
    if !bytes.starts_with(mcap::MAGIC) {
        return 0;
    }
    let Ok(stream) =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
    else {
        return 0;
    };
    stream.take_while(Result::is_ok).count() as u64
}

fn through_zenoh(
    runtime: &tokio::runtime::Runtime,
    bin_dir: &Path,
    work: &Path,
    plant: &PlantId,
    payloads: Vec<Vec<u8>>,
) -> Result<ThroughZenoh> {
    let messages = payloads.len() as u64;
    let port = free_port()?;
    let out: PathBuf = work.join("through-zenoh.mcap");
    let s = |v: &str| v.to_string();
    let mut recorder = spawn_service(
        bin_dir,
        work,
        "recorder",
        &[
            s("--out"),
            out.display().to_string(),
            s("--listen"),
            endpoint(port),
            s("--connect"),
            s(""),
            s("--keys"),
            format!("lifelong/{plant}/**"),
            s("--plant"),
            plant.to_string(),
        ],
    )?;
    let key = topics::io_key(plant);
    let (session, publish_seconds, first_put) = runtime.block_on(async {
        let session = open(peer_config(port)?).await?;
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(|e| anyhow!("publisher {key}: {e}"))?;
        wait_for_subscribers(&[&publisher], Duration::from_secs(20))
            .await
            .map_err(|e| e.context("the recorder did not subscribe"))?;
        let clock = Instant::now();
        for payload in payloads {
            publisher.put(payload).await.map_err(|e| anyhow!("publishing: {e}"))?;
        }
        let seconds = clock.elapsed().as_secs_f64();
        drop(publisher);
        anyhow::Ok((session, seconds, clock))
    })?;
    let what = format!("record {messages} messages");
    recorder.wait_for(Duration::from_secs(60), POLL_EVERY, &what, |_| messages_so_far(&out) >= messages)?;
    let recorded_seconds = first_put.elapsed().as_secs_f64();
    recorder.stop(Duration::from_secs(15))?;
    runtime.block_on(close(session));
    let recording = read(&out)?;
    let read_back = recording.on_topic(&key).count() as u64;
    if read_back != messages || !recording.summary().finished {
        bail!(
            "{} holds {read_back} of the {messages} messages published (finished: {})",
            out.display(),
            recording.summary().finished
        );
    }
    Ok(ThroughZenoh {
        messages,
        publish_msgs_per_s: messages as f64 / publish_seconds,
        recorded_msgs_per_s: messages as f64 / recorded_seconds,
        read_back,
    })
}

fn print(f: &RecorderFigures) {
    let p = &f.in_process;
    let z = &f.zenoh;
    let rows = vec![
        vec![
            "RecordingWriter in process (zstd, flush + sync every 0.5 s, finish)".to_string(),
            p.messages.to_string(),
            format!("{:.0}", p.msgs_per_s),
            format!("{} of {}", p.read_back, p.messages),
        ],
        vec![
            "publisher → Zenoh → lifelong-recorder → file (lower bound)".to_string(),
            z.messages.to_string(),
            format!("{:.0}", z.recorded_msgs_per_s),
            format!("{} of {}", z.read_back, z.messages),
        ],
        vec![
            "the publisher's puts alone (congestion control Block)".to_string(),
            z.messages.to_string(),
            format!("{:.0}", z.publish_msgs_per_s),
            "-".into(),
        ],
    ];
    print_table(
        &format!(
            "Recorder throughput (io samples, {:.0} bytes of JSON each; {:.1} bytes per message on disk; read back at {:.0} msgs/s)",
            f.payload_bytes_mean, p.bytes_per_message, p.read_back_msgs_per_s
        ),
        &["path", "messages", "msgs/s", "in the file"],
        &rows,
    );
}
