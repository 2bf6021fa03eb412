//! Files a service writes so that a crash leaves either the old or the new one (checkpoints),
//! and reads that name the file in their error.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

/// Writes `contents` to `path` so that it is either the old or the new file after a crash: a
/// temporary sibling, fsync, rename, fsync of the directory.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    write_atomic_synced(path, contents, true)
}

/// [`write_atomic`], with the fsyncs only if `sync`: without them the file still survives the
/// process being killed (the kernel has it), not a power loss, and costs far less.
pub fn write_atomic_synced(path: &Path, contents: &[u8], sync: bool) -> Result<()> {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".tmp-{}", std::process::id()));
    let tmp = path.with_file_name(name);
    let result = (|| -> Result<()> {
        let mut f =
            std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(contents).with_context(|| format!("cannot write {}", tmp.display()))?;
        if sync {
            f.sync_all().with_context(|| format!("cannot sync {}", tmp.display()))?;
        }
        std::fs::rename(&tmp, path)
            .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))?;
        if let Some(dir) = path.parent().filter(|p| sync && !p.as_os_str().is_empty()) {
            // Makes the rename itself durable.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Reads a text file, naming it in the error.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_atomic_write_replaces_the_file_and_leaves_nothing_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        write_atomic(&path, b"old").unwrap();
        write_atomic_synced(&path, b"new", false).unwrap();
        assert_eq!(read_text(&path).unwrap(), "new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let missing = dir.path().join("no-such-dir").join("state.json");
        assert!(write_atomic(&missing, b"x").is_err());
        assert!(format!("{:#}", read_text(&missing).unwrap_err()).contains("no-such-dir"));
    }
}
