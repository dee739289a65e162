//! `kennel validate`'s checks of the text files: the tables (poses, IMU,
//! jitter, trace), the calibration files (read as their users' tools read
//! them, and compared once per dataset with the calibration its config gives) and
//! dataset.json's contents (FORMAT.md).

use super::calib::calib_files;
use super::calib_text::{read_extrinsic_txt, read_intrinsic_txt, read_ocam_txt};
use super::tables::{parse_finite_csv, IMU_HEADER, JITTER_HEADER, POSES_HEADER, TRACE_HEADER};
use crate::config::Config;
use crate::pipeline::frame::FRAME_PERIOD_S;
use crate::pipeline::sequence::rig_of;
use kennel_render::ocam::OcamModel;
use kennel_render::pinhole::PinholeModel;
use serde_json::Value;
use std::path::Path;

/// FORMAT.md: imu.csv is sampled at 200 Hz or more.
const IMU_MAX_PERIOD_S: f64 = 1.0 / 200.0;

/// Checks a text file of a sequence or dataset.json; Ok for files it does not know.
pub fn check_text(cfg: &Config, rel: &str, data: &[u8]) -> Result<(), String> {
    let text = || std::str::from_utf8(data).map_err(|e| e.to_string());
    let file = rel.rsplit('/').next().unwrap_or(rel);
    if rel.contains("/calib/") {
        return check_calib(cfg, file, text()?);
    }
    match file {
        "poses.csv" => {
            check_frame_table(cfg, text()?, POSES_HEADER, true)?;
            check_unit_quaternions(text()?, &["q"])
        }
        "jitter.csv" => check_frame_table(cfg, text()?, JITTER_HEADER, false),
        "imu.csv" => check_imu(cfg, text()?),
        "trace.csv" => {
            let (h, rows) = parse_finite_csv(text()?)?;
            header_is(&h, TRACE_HEADER)?;
            let want = (cfg.dataset.frames as usize - 1) * 20;
            if rows.len() < want {
                return Err(format!("{} rows, expected at least {want}", rows.len()));
            }
            check_unit_quaternions(text()?, &["q", "nominal_q"])
        }
        "dataset.json" => check_dataset_json(cfg, text()?),
        _ if rel.ends_with(".json") => serde_json::from_slice::<Value>(data)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        // its content is checked against its JSON twin (validate_infos)
        _ if rel.ends_with(".pkl") => {
            if data.starts_with(&[0x80, 3]) && data.ends_with(b".") {
                Ok(())
            } else {
                Err("not a pickle of protocol 3 (no PROTO 3 opcode first or no STOP last)".into())
            }
        }
        _ => Ok(()),
    }
}

fn header_is(h: &[String], want: &str) -> Result<(), String> {
    if h.join(",") == want {
        Ok(())
    } else {
        Err(format!("header '{}', expected '{want}'", h.join(",")))
    }
}

/// Largest |norm - 1| of a written orientation: normalized in f32 (about
/// 6e-8 off unit length) and printed with 9 decimals (2e-9 more).
const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;

/// Every row's quaternions (columns `{prefix}w`, `x`, `y`, `z`) are unit.
fn check_unit_quaternions(text: &str, prefixes: &[&str]) -> Result<(), String> {
    let (h, rows) = parse_finite_csv(text)?;
    let col = |name: String| {
        h.iter()
            .position(|c| *c == name)
            .ok_or(format!("no column {name}"))
    };
    for prefix in prefixes {
        let cols = ["w", "x", "y", "z"]
            .map(|a| col(format!("{prefix}{a}")))
            .into_iter()
            .collect::<Result<Vec<usize>, String>>()?;
        for (k, r) in rows.iter().enumerate() {
            let norm = cols.iter().map(|&c| r[c] * r[c]).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                return Err(format!(
                    "row {k}: quaternion {prefix}w..{prefix}z has norm {norm:.9}, expected 1"
                ));
            }
        }
    }
    Ok(())
}

/// poses.csv and jitter.csv: one row per frame, `frame` = 0, 1, ..., and in
/// poses.csv `t_s` = frame / 10 s.
fn check_frame_table(cfg: &Config, text: &str, header: &str, timed: bool) -> Result<(), String> {
    let (h, rows) = parse_finite_csv(text)?;
    header_is(&h, header)?;
    let frames = cfg.dataset.frames as usize;
    if rows.len() != frames {
        return Err(format!(
            "{} rows, expected one per frame ({frames})",
            rows.len()
        ));
    }
    for (k, r) in rows.iter().enumerate() {
        if r[0] != k as f64 {
            return Err(format!("row {k}: frame {}, expected {k}", r[0]));
        }
        if timed && (r[1] - k as f64 * FRAME_PERIOD_S).abs() > 1e-6 {
            return Err(format!(
                "frame {k}: t_s {}, expected {}",
                r[1],
                k as f64 * FRAME_PERIOD_S
            ));
        }
    }
    Ok(())
}

/// imu.csv: times rising from 0 or before (kennel's: from the first sweep's
/// start, -0.1 s), at most 1/200 s apart, to the last frame.
fn check_imu(cfg: &Config, text: &str) -> Result<(), String> {
    let (h, rows) = parse_finite_csv(text)?;
    header_is(&h, IMU_HEADER)?;
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let last_frame_s = (cfg.dataset.frames - 1) as f64 * FRAME_PERIOD_S;
    let slack = 1e-6;
    match (t.first(), t.last()) {
        (Some(&a), Some(&b))
            if a <= IMU_MAX_PERIOD_S + slack && b >= last_frame_s - IMU_MAX_PERIOD_S - slack => {}
        _ => {
            return Err(format!(
                "samples span {:?} .. {:?} s, expected 0 .. {last_frame_s} s",
                t.first(),
                t.last()
            ))
        }
    }
    for (i, w) in t.windows(2).enumerate() {
        let dt = w[1] - w[0];
        if dt <= 0.0 || dt > IMU_MAX_PERIOD_S + slack {
            return Err(format!(
                "rows {} and {}: {dt} s apart, expected 0 < dt <= 1/200 s",
                i + 1,
                i + 2
            ));
        }
    }
    Ok(())
}

/// A calib/ file, read as its users read it (its agreement with the
/// config: [`calib_matches_config`]).
fn check_calib(cfg: &Config, file: &str, text: &str) -> Result<(), String> {
    let d = cfg.rig.resolution_divisor;
    let ocam = OcamModel::pal(d);
    match file {
        "pal_ocam.txt" => {
            let f = read_ocam_txt(text)?;
            if (f.width, f.height) != (ocam.width, ocam.height) {
                return Err(format!(
                    "image size {}x{}, but the raw images are {}x{}",
                    f.width, f.height, ocam.width, ocam.height
                ));
            }
        }
        "thermal_intrinsic.txt" | "polar_intrinsic.txt" => {
            read_intrinsic_txt(text)?;
        }
        "calib.json" => {
            serde_json::from_str::<Value>(text).map_err(|e| e.to_string())?;
        }
        _ if file.starts_with("extrinsic_") => {
            read_extrinsic_txt(text)?;
        }
        _ => {}
    }
    Ok(())
}

/// Every sequence's calib/ files equal, byte for byte, the calibration of
/// the dataset's config (resolution divisor, LiDAR mounting yaw, camera
/// latency), built once. Files that cannot be read are reported elsewhere.
pub fn calib_matches_config(out: &Path, cfg: &Config) -> Vec<String> {
    let d = cfg.rig.resolution_divisor;
    let want = calib_files(
        &OcamModel::pal(d),
        &PinholeModel::thermal(d),
        &PinholeModel::polar(d),
        &rig_of(cfg),
    );
    let mut problems = Vec::new();
    for i in 0..cfg.dataset.sequences {
        for (file, text) in &want {
            let rel = format!("sequences/{}/calib/{file}", cfg.sequence_name(i));
            match std::fs::read_to_string(out.join(&rel)) {
                Ok(t) if t != *text => problems.push(format!(
                    "{rel}: differs from the calibration of the dataset's config.toml (rig, resolution) {}",
                    where_they_differ(&t, text)
                )),
                _ => {}
            }
        }
    }
    problems
}

/// Where text `a` first departs from `b`: "from line N on" (1-based, N
/// one past the shorter where one is the start of the other), or, where
/// every line is the same, "in its line endings".
fn where_they_differ(a: &str, b: &str) -> String {
    // pieces with their line ends, so that CRLF or a last line without
    // its newline shows as that line
    let (pa, pb): (Vec<&str>, Vec<&str>) = (
        a.split_inclusive('\n').collect(),
        b.split_inclusive('\n').collect(),
    );
    match (0..pa.len().max(pb.len())).find(|&k| pa.get(k) != pb.get(k)) {
        Some(k) if pa.get(k).map(|l| l.trim_end()) == pb.get(k).map(|l| l.trim_end()) => {
            format!("in the line end of line {}", k + 1)
        }
        Some(k) => format!("from line {} on", k + 1),
        None => "in its line endings".to_string(),
    }
}

/// dataset.json: the contents FORMAT.md names, each value as config.toml
/// gives it (seed, config, classes, grid, sensors, sequences and splits,
/// the LiDAR's mount: train and eval read them there).
fn check_dataset_json(cfg: &Config, text: &str) -> Result<(), String> {
    let v: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    for key in [
        "kennel_version",
        "config",
        "seed",
        "classes",
        "grid",
        "sensors",
        "sequences",
        "grid_frame",
    ] {
        if v.get(key).is_none() {
            return Err(format!("key '{key}' missing"));
        }
    }
    if !v["kennel_version"].is_string() {
        return Err("kennel_version is not a string".into());
    }
    let differ = super::dataset_json::differences_from_config(cfg, &v);
    if let Some(first) = differ.first() {
        return Err(format!(
            "{} value(s) differ from what config.toml gives (written -> config), the first {first}",
            differ.len()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod where_tests {
    use super::where_they_differ;

    #[test]
    fn names_the_first_line_that_differs_and_line_end_changes() {
        let want = "a\nb\nc\n";
        assert_eq!(where_they_differ("a\nB\nc\n", want), "from line 2 on");
        assert_eq!(where_they_differ("a\nb\n", want), "from line 3 on");
        assert_eq!(where_they_differ("a\nb\nc\nd\n", want), "from line 4 on");
        assert_eq!(
            where_they_differ("a\r\nb\nc\n", want),
            "in the line end of line 1"
        );
        assert_eq!(
            where_they_differ("a\nb\nc", want),
            "in the line end of line 3"
        );
    }
}
