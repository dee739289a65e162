//! The per-sequence journal: one JSON line per finished file, appended as
//! frames complete (any order), rewritten sorted once the sequence is done.
//! `--resume` and the index step read it; a torn last line is ignored.

use super::atomic::{matches_on_disk, write_atomic, FileRecord};
use super::layout::journal_file;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// An open journal.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl Journal {
    /// Opens (creating) the journal of `seq` for appending; `truncate` starts it afresh.
    pub fn open(out: &Path, seq: &str, truncate: bool) -> Result<Journal> {
        let path = out.join(journal_file(seq));
        std::fs::create_dir_all(path.parent().expect("parent"))
            .with_context(|| format!("cannot create {}", path.display()))?;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        if truncate {
            file.set_len(0)?;
        }
        Ok(Journal {
            path,
            file: Mutex::new(file),
        })
    }

    /// Appends finished files (one write per call, so lines stay whole).
    pub fn append(&self, recs: &[FileRecord]) -> Result<()> {
        let mut buf = String::new();
        for r in recs {
            buf.push_str(&serde_json::to_string(r)?);
            buf.push('\n');
        }
        let mut f = self.file.lock().expect("journal lock");
        f.write_all(buf.as_bytes())
            .with_context(|| format!("cannot append to {}", self.path.display()))
    }
}

/// Reads a journal: the last record per path wins; unparsable lines are skipped.
pub fn read_records(out: &Path, seq: &str) -> BTreeMap<String, FileRecord> {
    let mut map = BTreeMap::new();
    if let Ok(text) = std::fs::read_to_string(out.join(journal_file(seq))) {
        for line in text.lines() {
            if let Ok(r) = serde_json::from_str::<FileRecord>(line) {
                map.insert(r.path.clone(), r);
            }
        }
    }
    map
}

/// Records of `paths` that are journaled and intact on disk; `None` if any is missing.
pub fn complete(
    out: &Path,
    records: &BTreeMap<String, FileRecord>,
    paths: &[String],
) -> Option<Vec<FileRecord>> {
    paths
        .iter()
        .map(|p| records.get(p).filter(|r| matches_on_disk(out, r)).cloned())
        .collect()
}

/// Rewrites the journal sorted by path (deterministic bytes once a sequence is done).
pub fn finalize(out: &Path, seq: &str) -> Result<()> {
    let recs = read_records(out, seq);
    let mut text = String::new();
    for r in recs.values() {
        text.push_str(&serde_json::to_string(r)?);
        text.push('\n');
    }
    write_atomic(out, &journal_file(seq), text.as_bytes())?;
    Ok(())
}
