//! Which kennel build writes an OUT. Output bytes are a function of the
//! config, the seed and the build (every rendering change changes them, while
//! the version number stays), so frames of two builds must not mix in one
//! dataset: a shard or a `--resume` run of another build into an unfinished
//! OUT is refused. The build is named by its executable's SHA-256, which a
//! cluster's container image or a copied binary keeps, and which changes with
//! any rebuild that changes the code.

use crate::dataset::atomic::sha256_hex;
use crate::dataset::layout::STATE_DIR;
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

/// Records `build` as the OUT's build, or checks that OUT was started by
/// it. An OUT whose every frame is complete (`complete()`, asked only when
/// the builds differ: the run will write no frame, only the dataset's
/// shared files) takes any build. The first
/// writer wins: the file is created exclusively, and a second shard starting
/// at the same time reads the first one's.
pub fn check_or_record(out: &Path, build: &str, complete: &dyn Fn() -> bool) -> Result<()> {
    let file = out.join(BUILD_FILE);
    match std::fs::read_to_string(&file) {
        Ok(old) if old.trim() == build => Ok(()),
        Ok(old) => {
            if complete() {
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
            let dir = out.join(STATE_DIR);
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            // written whole to a temporary file of its own, then linked in
            // place: a link fails where the name exists (another shard was first)
            let mut builder = tempfile::Builder::new();
            builder.prefix(".build.");
            #[cfg(unix)]
            {
                // readable by the other users' shards (0666 less the umask)
                use std::os::unix::fs::PermissionsExt;
                builder.permissions(std::fs::Permissions::from_mode(0o666));
            }
            let mut tmp = builder
                .tempfile_in(&dir)
                .with_context(|| format!("cannot write in {}", dir.display()))?;
            std::io::Write::write_all(&mut tmp, build.as_bytes())
                .with_context(|| format!("cannot write {}", tmp.path().display()))?;
            let linked = std::fs::hard_link(tmp.path(), &file);
            drop(tmp);
            match linked {
                Ok(()) => Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    check_or_record(out, build, complete)
                }
                Err(e) => Err(e).with_context(|| format!("cannot write {}", file.display())),
            }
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
        check_or_record(out, "aaaa", &|| false).unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join(BUILD_FILE)).unwrap(),
            "aaaa"
        );
        check_or_record(out, "aaaa", &|| false).unwrap();
        let e = check_or_record(out, "bbbb", &|| false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("another kennel build") && e.contains("aaaa"),
            "{e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
        // every frame complete: the run writes none, any build may look
        check_or_record(out, "bbbb", &|| true).unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join(BUILD_FILE)).unwrap(),
            "aaaa"
        );
        // the first of two writers wins, the second is refused, no file left over
        let fresh = tempfile::tempdir().unwrap();
        let path = fresh.path();
        let results: Vec<bool> = std::thread::scope(|s| {
            let hs: Vec<_> = ["cccc", "dddd"]
                .into_iter()
                .map(|b| s.spawn(move || check_or_record(path, b, &|| false).is_ok()))
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(results.iter().filter(|&&ok| ok).count(), 1, "{results:?}");
        let names: Vec<String> = std::fs::read_dir(path.join(STATE_DIR))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert_eq!(names, ["build"]);
        // this process' own id is a SHA-256
        let id = build_id().unwrap();
        assert!(id.len() == 64 && id.bytes().all(|b| b.is_ascii_hexdigit()));
        assert_eq!(build_id().unwrap(), id);
    }
}
