//! Files of a run: atomic writes, and the run directories that never
//! overwrite one another.

use crate::SceneError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically: a temporary file in the same directory,
/// flushed and synced, then renamed over the target. Readers never see a partial file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| SceneError::input(format!("{}: not a file path", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        SceneError::io(format!("cannot write {}: {e}", path.display()))
    })
}

/// Files that mark a directory as holding a run or an ensemble.
pub const RUN_MARKERS: &[&str] = &[
    "summary.json",
    "timeseries.csv",
    "checkpoint.bin",
    "config.toml",
    crate::ensemble::MANIFEST,
];

/// `dir` for a new run, refused when it already holds a run or an ensemble
/// (one of [`RUN_MARKERS`]).
pub fn check_new_dir(dir: &Path) -> Result<(), SceneError> {
    if let Some(m) = RUN_MARKERS.iter().find(|m| dir.join(m).exists()) {
        return Err(SceneError::input(format!(
            "{} already holds a run ({m} exists): choose another --out, or continue it with --resume {}",
            dir.display(),
            dir.display()
        )));
    }
    Ok(())
}

/// A new folder `parent/stem-NNN` (NNN from 001), created here, so that no
/// run ever writes into another's folder.
pub fn new_numbered_dir(parent: &Path, stem: &str) -> Result<PathBuf, SceneError> {
    std::fs::create_dir_all(parent)
        .map_err(|e| SceneError::io(format!("cannot create {}/: {e}", parent.display())))?;
    for k in 1..100_000u32 {
        let dir = parent.join(format!("{stem}-{k:03}"));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(SceneError::io(format!(
                    "cannot create {}: {e}",
                    dir.display()
                )))
            }
        }
    }
    Err(SceneError::input(format!(
        "{} holds too many runs named {stem}-NNN; pass --out DIR",
        parent.display()
    )))
}

/// The ending of an English noun counted `n` times: "" for one, "s" otherwise.
pub fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}
