//! `kennel validate`: checks every file of the contract against the dataset's
//! own config: presence, manifest sizes and hashes, dtypes, shapes, ranges,
//! and the info files against the files they point to.

use super::atomic::{sha256_hex, FileRecord, TEMP_MARKER};
use super::index::{dataset_config, expected_files};
use super::layout::{CONFIG_TOML, DATASET_JSON, INFO_FILES, MANIFEST, STATE_DIR};
use super::validate_infos::check_infos;
use super::validate_text::{calib_matches_config, check_text};
use crate::config::Config;
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{Cursor, Read};
use std::path::Path;

/// Validates OUT; returns the list of problems (empty = valid).
pub fn validate(out: &Path) -> Vec<String> {
    let cfg = match dataset_config(out) {
        Ok(c) => c,
        Err(e) => return vec![format!("{e:#}")],
    };
    let mut problems = Vec::new();
    // an unfinished dataset (a shard still to run) first, in one line: the
    // problems below are its consequences. Known from the journal, so a
    // copy without its `.kennel` state is not called unfinished
    let journaled = out.join(STATE_DIR).join("journal").is_dir();
    let unfinished: Vec<String> = (0..cfg.dataset.sequences)
        .map(|i| cfg.sequence_name(i))
        .filter(|s| journaled && super::index::first_missing(out, &cfg, s).is_some())
        .collect();
    if !unfinished.is_empty() {
        problems.push(format!(
            "unfinished: {} of {} sequences lack frames or hold damaged files (first {}): finish them (the shards still to run, or `kennel generate --resume` for damage), then `kennel index`",
            unfinished.len(),
            cfg.dataset.sequences,
            unfinished[0]
        ));
    }
    // without a manifest, nothing is reported as unlisted (one problem says why)
    let mut have_manifest = true;
    let manifest = match std::fs::read_to_string(out.join(MANIFEST)) {
        Ok(t) => {
            let mut m = BTreeMap::new();
            for (n, line) in t.lines().enumerate() {
                match serde_json::from_str::<FileRecord>(line) {
                    Ok(r) => {
                        m.insert(r.path.clone(), r);
                    }
                    Err(e) => problems.push(format!("{MANIFEST}:{}: {e}", n + 1)),
                }
            }
            m
        }
        Err(e) => {
            have_manifest = false;
            problems.push(format!(
                "{MANIFEST}: {e} (run `kennel index` once every shard has finished)"
            ));
            BTreeMap::new()
        }
    };
    let mut expected: Vec<String> = vec![DATASET_JSON.into(), CONFIG_TOML.into()];
    expected.extend(INFO_FILES.iter().map(|s| s.to_string()));
    for i in 0..cfg.dataset.sequences {
        expected.extend(expected_files(&cfg, &cfg.sequence_name(i)));
    }
    for p in &expected {
        if have_manifest && !manifest.contains_key(p) {
            problems.push(format!("{p}: not listed in {MANIFEST}"));
        }
    }
    let wanted: BTreeSet<&str> = expected.iter().map(String::as_str).collect();
    for p in manifest.keys().filter(|p| !wanted.contains(p.as_str())) {
        problems.push(format!(
            "{MANIFEST}: lists {p}, which is no file of this dataset"
        ));
    }
    problems.extend(stray_files(out, &wanted));
    // absent files: one line per sequence (an unfinished run has hundreds)
    let (present, absent): (Vec<&String>, Vec<&String>) =
        expected.iter().partition(|p| out.join(p).is_file());
    let mut absent_by_seq: BTreeMap<&str, Vec<&String>> = BTreeMap::new();
    for p in absent {
        let seq = p
            .strip_prefix("sequences/")
            .and_then(|r| r.split('/').next())
            .unwrap_or("");
        absent_by_seq.entry(seq).or_default().push(p);
    }
    for (seq, files) in absent_by_seq {
        if seq.is_empty() {
            problems.extend(files.iter().map(|p| format!("{p}: missing")));
        } else {
            problems.push(format!(
                "sequence {seq}: {} missing, the first {} (an unfinished run: generate --resume, then kennel index)",
                match files.len() {
                    1 => "1 file".to_string(),
                    n => format!("{n} files"),
                },
                files[0]
            ));
        }
    }
    let mut file_problems: Vec<String> = present
        .par_iter()
        .flat_map_iter(|p| check_file(out, &cfg, p, manifest.get(*p)))
        .collect();
    problems.append(&mut file_problems);
    problems.extend(check_infos(out, &cfg));
    problems.extend(calib_matches_config(out, &cfg));
    // occ (SurroundOcc rows) and occ3d semantics must describe the same labels
    let frames: Vec<(String, u32)> = (0..cfg.dataset.sequences)
        .flat_map(|i| (0..cfg.dataset.frames).map(move |k| (i, k)))
        .map(|(i, k)| (cfg.sequence_name(i), k))
        .collect();
    let mut cross: Vec<String> = frames
        .par_iter()
        .filter_map(|(seq, k)| occ_matches_occ3d(out, seq, *k).err())
        .collect();
    problems.append(&mut cross);
    problems
}

/// Files under the dataset's own folders (sequences/, infos/) that are not
/// in it, and temporary files anywhere but `.kennel`; other top-level files
/// (a preview, a report) are the user's.
fn stray_files(out: &Path, wanted: &BTreeSet<&str>) -> Vec<String> {
    fn walk(dir: &Path, rel: &str, found: &mut Vec<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let r = if rel.is_empty() {
                name.clone()
            } else {
                format!("{rel}/{name}")
            };
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                if r != STATE_DIR {
                    walk(&e.path(), &r, found);
                }
            } else {
                found.push(r);
            }
        }
    }
    let mut found = Vec::new();
    walk(out, "", &mut found);
    found.sort();
    found
        .into_iter()
        .filter_map(|r| {
            if r.contains(TEMP_MARKER) {
                Some(format!(
                    "{r}: a temporary file left by an interrupted write; delete it"
                ))
            } else if (r.starts_with("sequences/") || r.starts_with("infos/"))
                && !wanted.contains(r.as_str())
            {
                Some(format!("{r}: no file of this dataset"))
            } else {
                None
            }
        })
        .collect()
}

fn check_file(out: &Path, cfg: &Config, rel: &str, rec: Option<&FileRecord>) -> Vec<String> {
    let data = match std::fs::read(out.join(rel)) {
        Ok(d) => d,
        Err(e) => return vec![format!("{rel}: cannot be read ({e})")],
    };
    let mut p = Vec::new();
    if let Some(r) = rec {
        if r.bytes != data.len() as u64 {
            p.push(format!(
                "{rel}: size {} but the manifest says {}",
                data.len(),
                r.bytes
            ));
        } else if r.sha256 != sha256_hex(&data) {
            p.push(format!("{rel}: sha256 does not match the manifest"));
        }
    }
    if let Err(e) = check_content(cfg, rel, &data) {
        // one line per problem (a parser's error may draw its context below)
        p.push(format!(
            "{rel}: {}",
            e.lines().next().unwrap_or("").trim_end()
        ));
    }
    p
}

fn dir_of(rel: &str) -> &str {
    // sequences/SEQ/DIR/FILE or sequences/SEQ/gt/DIR/FILE
    let parts: Vec<&str> = rel.split('/').collect();
    if parts.len() >= 4 && parts[0] == "sequences" {
        let start = "sequences/".len() + parts[1].len() + 1;
        let end = rel.rfind('/').unwrap_or(rel.len());
        &rel[start..end]
    } else {
        ""
    }
}

fn check_content(cfg: &Config, rel: &str, data: &[u8]) -> Result<(), String> {
    let d = cfg.rig.resolution_divisor;
    let dims = |w: u32, h: u32| (w / d, h / d);
    let img = |want: (u32, u32), color: image::ColorType| -> Result<(), String> {
        let im = image::load_from_memory(data).map_err(|e| format!("cannot decode image: {e}"))?;
        if (im.width(), im.height()) != want {
            return Err(format!(
                "image is {}x{}, expected {}x{}",
                im.width(),
                im.height(),
                want.0,
                want.1
            ));
        }
        if im.color() != color {
            return Err(format!("pixel type {:?}, expected {:?}", im.color(), color));
        }
        Ok(())
    };
    use image::ColorType::*;
    match dir_of(rel) {
        "pal" => img(dims(2448, 2048), Rgb8),
        "pal_erp" => img(dims(4096, 512), Rgb8),
        "thermal" => img(dims(640, 512), L8),
        "thermal_raw" => img(dims(640, 512), L16),
        "polar" => img(dims(1224, 1024), Rgba8),
        "gt/pal_erp_semantic" => img(dims(4096, 512), L8).and_then(|_| labels_in_range(data)),
        "gt/pal_erp_depth" | "gt/pal_erp_instance" => img(dims(4096, 512), L16),
        "gt/thermal_semantic" => img(dims(640, 512), L8).and_then(|_| labels_in_range(data)),
        "gt/thermal_depth" | "gt/thermal_instance" => img(dims(640, 512), L16),
        "gt/polar_semantic" => img(dims(1224, 1024), L8).and_then(|_| labels_in_range(data)),
        "gt/polar_depth" | "gt/polar_instance" => img(dims(1224, 1024), L16),
        "lidar" => check_lidar(data),
        "occ" => check_occ(data),
        "occ3d" => check_occ3d(data),
        _ => check_text(cfg, rel, data),
    }
}

/// Semantic images hold class ids 0..12 (0 = sky or no surface).
fn labels_in_range(data: &[u8]) -> Result<(), String> {
    let im = image::load_from_memory(data)
        .map_err(|e| e.to_string())?
        .into_luma8();
    match im.as_raw().iter().find(|&&v| v > 12) {
        Some(v) => Err(format!("class id {v} outside 0..12")),
        None => Ok(()),
    }
}

fn check_lidar(data: &[u8]) -> Result<(), String> {
    if data.len() % 20 != 0 {
        return Err(format!(
            "{} bytes is not a whole number of 5 x float32 rows",
            data.len()
        ));
    }
    for (i, row) in data.chunks_exact(20).enumerate() {
        let v: Vec<f32> = row
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!("row {i}: non-finite value"));
        }
        if !(0.0..=255.0).contains(&v[3]) {
            return Err(format!("row {i}: intensity {} outside 0..255", v[3]));
        }
        if v[3].fract() != 0.0 {
            return Err(format!(
                "row {i}: intensity {} is not a whole reflectivity code (the sensor's byte)",
                v[3]
            ));
        }
        if !(-0.1001..=0.0).contains(&v[4]) {
            return Err(format!("row {i}: dt {} outside [-0.1, 0]", v[4]));
        }
    }
    Ok(())
}

fn read_npy(data: &[u8]) -> Result<npyz::NpyFile<&[u8]>, String> {
    npyz::NpyFile::new(data).map_err(|e| format!("not an npy file: {e}"))
}

fn check_occ(data: &[u8]) -> Result<(), String> {
    let f = read_npy(data)?;
    let descr = f.dtype().descr();
    if descr != "'<i8'" {
        return Err(format!("dtype {descr}, expected '<i8' (int64)"));
    }
    let shape = f.shape().to_vec();
    if shape.len() != 2 || shape[1] != 4 {
        return Err(format!("shape {shape:?}, expected (N, 4)"));
    }
    let v: Vec<i64> = f.into_vec().map_err(|e| e.to_string())?;
    for r in v.chunks_exact(4) {
        if !(0..64).contains(&r[0]) || !(0..64).contains(&r[1]) || !(0..16).contains(&r[2]) {
            return Err(format!(
                "voxel index {:?} outside the 64 x 64 x 16 grid",
                &r[..3]
            ));
        }
        if !(1..=12).contains(&r[3]) {
            return Err(format!("label {} outside 1..12", r[3]));
        }
    }
    Ok(())
}

/// The arrays of an occ3d npz (FORMAT.md).
const OCC3D_KEYS: [&str; 6] = [
    "semantics",
    "semantics_oracle",
    "mask_lidar",
    "mask_camera",
    "mask_thermal",
    "mask_polar",
];

fn check_occ3d(data: &[u8]) -> Result<(), String> {
    let mut z =
        zip::ZipArchive::new(Cursor::new(data)).map_err(|e| format!("not an npz file: {e}"))?;
    for key in OCC3D_KEYS {
        let mut buf = Vec::new();
        z.by_name(&format!("{key}.npy"))
            .map_err(|_| format!("key {key} missing"))?
            .read_to_end(&mut buf)
            .map_err(|e| e.to_string())?;
        let f = read_npy(&buf)?;
        let descr = f.dtype().descr();
        if descr != "'|u1'" {
            return Err(format!("{key}: dtype {descr}, expected uint8"));
        }
        if f.shape() != [64, 64, 16] {
            return Err(format!(
                "{key}: shape {:?}, expected (64, 64, 16)",
                f.shape()
            ));
        }
        let v: Vec<u8> = f.into_vec().map_err(|e| e.to_string())?;
        // masks 0/1; the oracle is exact (0 free, 1..12); the protocol
        // labels may say 255 (unknown) as Occ3D's do
        let (ok, range) = match key {
            k if k.starts_with("mask") => (v.iter().all(|&x| x <= 1), "0 or 1"),
            "semantics_oracle" => (v.iter().all(|&x| x <= 12), "0..12"),
            _ => (v.iter().all(|&x| x <= 12 || x == 255), "0..12 or 255"),
        };
        if !ok {
            return Err(format!("{key}: values out of range (expected {range})"));
        }
    }
    Ok(())
}

/// The occupied voxels of occ/*.npy equal the non-free, non-ignore voxels of occ3d semantics.
fn occ_matches_occ3d(out: &Path, seq: &str, k: u32) -> Result<(), String> {
    use super::layout::frame_file;
    let occ_rel = frame_file(seq, "occ", k, "npy");
    let Ok(occ) = std::fs::read(out.join(&occ_rel)) else {
        return Ok(());
    };
    let Ok(f) = npyz::NpyFile::new(&occ[..]) else {
        return Ok(());
    };
    let Ok(rows) = f.into_vec::<i64>() else {
        return Ok(());
    };
    let Ok(sem) =
        super::stats::read_npz_u8(&out.join(frame_file(seq, "occ3d", k, "npz")), "semantics")
    else {
        return Ok(());
    };
    if sem.len() != 64 * 64 * 16 {
        return Ok(());
    }
    let mut dense = vec![0u8; sem.len()];
    for r in rows.chunks_exact(4) {
        if (0..64).contains(&r[0]) && (0..64).contains(&r[1]) && (0..16).contains(&r[2]) {
            dense[((r[0] * 64 + r[1]) * 16 + r[2]) as usize] = r[3] as u8;
        }
    }
    let expected: Vec<u8> = sem.iter().map(|&v| if v == 255 { 0 } else { v }).collect();
    if dense != expected {
        return Err(format!(
            "{occ_rel}: occupied voxels differ from occ3d semantics"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::encode::{npy_u8, npz};

    /// An occ3d npz of all-free grids with `key` replaced by `grid`.
    fn occ3d_with(key: &str, grid: &[u8]) -> Vec<u8> {
        let members: Vec<(&str, Vec<u8>)> = OCC3D_KEYS
            .iter()
            .map(|&k| {
                let v = if k == key {
                    grid.to_vec()
                } else {
                    vec![0u8; 65_536]
                };
                (k, npy_u8(&[64, 64, 16], &v).unwrap())
            })
            .collect();
        npz(&members).unwrap()
    }

    #[test]
    fn lidar_rows_need_whole_intensity_codes_in_range() {
        let rows = |intensity: f32| -> Vec<u8> {
            [1.0f32, 2.0, 0.5, intensity, -0.05]
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect()
        };
        assert_eq!(check_lidar(&rows(82.0)), Ok(()));
        assert_eq!(check_lidar(&rows(0.0)), Ok(()));
        assert_eq!(check_lidar(&rows(255.0)), Ok(()));
        let e = check_lidar(&rows(82.5)).unwrap_err();
        assert!(
            e.contains("intensity 82.5 is not a whole reflectivity code"),
            "{e}"
        );
        assert!(check_lidar(&rows(256.0))
            .unwrap_err()
            .contains("outside 0..255"));
    }

    #[test]
    fn occ3d_label_ranges_per_array() {
        let mut grid = vec![0u8; 65_536];
        assert_eq!(check_occ3d(&occ3d_with("semantics", &grid)), Ok(()));
        grid[100] = 255;
        // unknown is a protocol label, never the oracle's nor a mask's
        assert_eq!(check_occ3d(&occ3d_with("semantics", &grid)), Ok(()));
        let e = check_occ3d(&occ3d_with("semantics_oracle", &grid)).unwrap_err();
        assert!(
            e.starts_with("semantics_oracle: values out of range"),
            "{e}"
        );
        assert!(check_occ3d(&occ3d_with("mask_camera", &grid)).is_err());
        grid[100] = 13;
        assert!(check_occ3d(&occ3d_with("semantics", &grid)).is_err());
    }
}
