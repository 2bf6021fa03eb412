//! Splitting a recording into several files, as rosbag2 does: a new file when the current one
//! reaches a size or spans a duration.

use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// When to start a new file; both limits off means one file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SplitPolicy {
    /// Largest file size (bytes); checked after each flush, so a file may exceed it by up to
    /// one second of data.
    pub max_bytes: Option<u64>,
    /// Longest span of log times in one file (ns).
    pub max_duration_ns: Option<u64>,
}

impl SplitPolicy {
    /// True when files are split at all.
    pub fn splits(&self) -> bool {
        self.max_bytes.is_some() || self.max_duration_ns.is_some()
    }

    /// Whether a message logged at `log_time_ns` should go to a new file, given the current
    /// file's size and first log time.
    pub fn should_split(&self, bytes: u64, first_log_time_ns: Option<u64>, log_time_ns: u64) -> bool {
        let Some(first) = first_log_time_ns else { return false };
        self.max_bytes.is_some_and(|max| bytes >= max)
            || self.max_duration_ns.is_some_and(|max| log_time_ns.saturating_sub(first) >= max)
    }
}

/// Path of file `index` of a recording asked for at `base`: `base` itself when not splitting,
/// else `<stem>_<index>.mcap` beside it (rosbag2's naming).
pub fn split_path(base: &Path, index: usize, splitting: bool) -> PathBuf {
    if !splitting {
        return base.to_path_buf();
    }
    let stem =
        base.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "recording".into());
    base.with_file_name(format!("{stem}_{index}.mcap"))
}

/// A writer that counts the size of what it has written (its largest offset), readable from
/// another handle while the writer is owned elsewhere.
#[derive(Debug)]
pub struct CountingWriter<W> {
    inner: W,
    position: u64,
    size: Arc<AtomicU64>,
}

impl<W> CountingWriter<W> {
    /// Wraps `inner`, which must be at offset 0.
    pub fn new(inner: W) -> Self {
        Self { inner, position: 0, size: Arc::new(AtomicU64::new(0)) }
    }

    /// A handle on the size written.
    pub fn size(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.size)
    }

    /// The wrapped writer.
    pub fn into_inner(self) -> W {
        self.inner
    }
}

impl<W: Write> Write for CountingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        self.size.fetch_max(self.position, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Seek> Seek for CountingWriter<W> {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.position = self.inner.seek(pos)?;
        Ok(self.position)
    }
}
