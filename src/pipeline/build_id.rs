//! Which kennel build writes an OUT. Output bytes are a function of the
//! config, the seed and the build (every rendering change changes them, while
//! the version number stays), so frames of two builds must not mix in one
//! dataset: a shard or a `--resume` run of another build into an unfinished
//! OUT is refused. The build is named by its executable's SHA-256, which a
//! cluster's container image or a copied binary keeps, and which changes with
//! any rebuild that changes the code.

use crate::dataset::atomic::{sha256_hex, write_atomic};
use crate::dataset::layout::{MANIFEST, STATE_DIR};
use anyhow::{bail, Context, Result};
use std::path::Path;
use std::sync::OnceLock;

/// `.kennel/build`: the build that started the OUT (not part of the contract).
pub const BUILD_FILE: &str = ".kennel/build";

/// The SHA-256 (hex) of this process' executable, read once.
pub fn build_id() -> Result<&'static str> {
    static ID: OnceLock<String> = OnceLock::new();
    if let Some(id) = ID.get() {
        return Ok(id);
    }
    let exe = std::env::current_exe().context("cannot locate the kennel executable")?;
    let bytes = std::fs::read(&exe).with_context(|| format!("cannot read {}", exe.display()))?;
    Ok(ID.get_or_init(|| sha256_hex(&bytes)))
}

/// Records `build` as the OUT's build, or checks that an unfinished OUT
/// (no manifest yet) was started by it. A finished OUT takes any build: a
/// `--resume` there writes no frame.
pub fn check_or_record(out: &Path, build: &str) -> Result<()> {
    let file = out.join(BUILD_FILE);
    match std::fs::read_to_string(&file) {
        Ok(old) if old.trim() == build => Ok(()),
        Ok(old) => {
            if out.join(MANIFEST).exists() {
                return Ok(());
            }
            bail!(
                "output {} was started by another kennel build (executable sha256 {}, this one {}): \
                 its frames and this build's would mix; finish it with that build, or remove it or \
                 choose another --out",
                out.display(),
                short(old.trim()),
                short(build)
            )
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            std::fs::create_dir_all(out.join(STATE_DIR))
                .with_context(|| format!("cannot create {}", out.join(STATE_DIR).display()))?;
            write_atomic(out, BUILD_FILE, build.as_bytes())?;
            Ok(())
        }
        Err(e) => Err(e).with_context(|| format!("cannot read {}", file.display())),
    }
}

fn short(id: &str) -> &str {
    &id[..id.len().min(12)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unfinished_out_takes_only_its_own_build() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        check_or_record(out, "aaaa").unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join(BUILD_FILE)).unwrap(),
            "aaaa"
        );
        check_or_record(out, "aaaa").unwrap();
        let e = check_or_record(out, "bbbb").unwrap_err().to_string();
        assert!(
            e.contains("another kennel build") && e.contains("aaaa"),
            "{e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
        // once finished (indexed), a resume writes nothing: any build may look
        std::fs::write(out.join(MANIFEST), "").unwrap();
        check_or_record(out, "bbbb").unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join(BUILD_FILE)).unwrap(),
            "aaaa"
        );
        // this process' own id is a SHA-256
        let id = build_id().unwrap();
        assert!(id.len() == 64 && id.bytes().all(|b| b.is_ascii_hexdigit()));
        assert_eq!(build_id().unwrap(), id);
    }
}
