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
/// The temporary name is new to the directory (created exclusively, with a
/// random part): shards on other hosts, or each PID 1 in its own container,
/// write the dataset's shared files into one OUT side by side. A failed
/// write removes its temporary file.
pub fn write_atomic(out: &Path, rel: &str, data: &[u8]) -> Result<FileRecord> {
    use std::io::Write;
    let path = out.join(rel);
    let dir = path.parent().expect("file paths have a parent");
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create directory {}", dir.display()))?;
    let name = path.file_name().expect("file name").to_string_lossy();
    let prefix = format!(".{name}{TEMP_MARKER}");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    #[cfg(unix)]
    {
        // the mode std::fs::write gives (0666 less the umask), not 0600
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder
        .tempfile_in(dir)
        .with_context(|| format!("cannot create a temporary file in {}", dir.display()))?;
    tmp.write_all(data)
        .with_context(|| format!("cannot write {}", tmp.path().display()))?;
    let tmp_name = tmp.path().display().to_string();
    tmp.persist(&path)
        .with_context(|| format!("cannot rename {tmp_name} to {}", path.display()))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn concurrent_writers_of_one_file_do_not_collide() {
        // shards in containers all run as PID 1: the same process id wrote
        // the same temporary name, and one's rename found it gone
        let dir = tempfile::tempdir().unwrap();
        std::thread::scope(|s| {
            for k in 0..8u8 {
                let out = dir.path();
                s.spawn(move || {
                    for j in 0..40u8 {
                        write_atomic(out, "infos/shared.json", &[k, j]).unwrap();
                    }
                });
            }
        });
        let got = std::fs::read(dir.path().join("infos/shared.json")).unwrap();
        assert_eq!((got.len(), got[1]), (2, 39), "{got:?}");
        assert_eq!(
            remove_temp_files(dir.path()).unwrap(),
            0,
            "temporary files left"
        );
    }

    #[test]
    fn files_get_the_mode_of_a_plain_write_and_their_record() {
        let dir = tempfile::tempdir().unwrap();
        let rec = write_atomic(dir.path(), "a/b.bin", b"kennel").unwrap();
        assert_eq!(
            rec,
            FileRecord {
                path: "a/b.bin".into(),
                bytes: 6,
                sha256: sha256_hex(b"kennel"),
            }
        );
        assert!(matches_on_disk(dir.path(), &rec));
        std::fs::write(dir.path().join("plain.bin"), b"x").unwrap();
        let mode = |p: &str| std::fs::metadata(dir.path().join(p)).unwrap().permissions();
        assert_eq!(mode("a/b.bin"), mode("plain.bin"));
        // a failed write (the target is a directory) leaves no temporary file
        std::fs::create_dir(dir.path().join("a/c.bin")).unwrap();
        std::fs::write(dir.path().join("a/c.bin/x"), b"x").unwrap();
        assert!(write_atomic(dir.path(), "a/c.bin", b"y").is_err());
        assert_eq!(remove_temp_files(dir.path()).unwrap(), 0);
    }
}
