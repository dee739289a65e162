//! Atomic file writes (temporary name, fsync-free rename) with size and hash.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// A finished file as the manifest lists it.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct FileRecord {
    /// Path relative to OUT, with '/' separators.
    pub path: String,
    pub bytes: u64,
    /// Lower-case hex SHA-256 of the content.
    pub sha256: String,
}

/// Marker in the names of temporary files; leftovers of a killed run carry it.
pub const TEMP_MARKER: &str = ".kennel-tmp-";

/// Hex SHA-256 of bytes.
pub fn sha256_hex(data: &[u8]) -> String {
    let d = Sha256::digest(data);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes `data` to `out/rel` through a temporary file in the same directory.
pub fn write_atomic(out: &Path, rel: &str, data: &[u8]) -> Result<FileRecord> {
    let path = out.join(rel);
    let dir = path.parent().expect("file paths have a parent");
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create directory {}", dir.display()))?;
    let name = path.file_name().expect("file name").to_string_lossy();
    let tmp = dir.join(format!(".{name}{TEMP_MARKER}{}", std::process::id()));
    std::fs::write(&tmp, data).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(FileRecord {
        path: rel.to_string(),
        bytes: data.len() as u64,
        sha256: sha256_hex(data),
    })
}

/// True when `out/rec.path` exists with the recorded size and hash.
pub fn matches_on_disk(out: &Path, rec: &FileRecord) -> bool {
    let p = out.join(&rec.path);
    match std::fs::metadata(&p) {
        Ok(m) if m.len() == rec.bytes => std::fs::read(&p)
            .map(|d| sha256_hex(&d) == rec.sha256)
            .unwrap_or(false),
        _ => false,
    }
}

/// Removes leftover temporary files under `dir` (from a killed run).
pub fn remove_temp_files(dir: &Path) -> std::io::Result<usize> {
    let mut n = 0;
    if !dir.exists() {
        return Ok(0);
    }
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let p = entry.path();
        if entry.file_type()?.is_dir() {
            n += remove_temp_files(&p)?;
        } else if p
            .file_name()
            .is_some_and(|f| f.to_string_lossy().contains(TEMP_MARKER))
        {
            std::fs::remove_file(&p)?;
            n += 1;
        }
    }
    Ok(n)
}
