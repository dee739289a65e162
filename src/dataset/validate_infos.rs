//! `kennel validate`'s checks of the info files: the keys and types
//! FORMAT.md gives them, the keyframes they list, the files they point to,
//! and agreement with the files they describe (poses.csv, calib.json).

use super::index::split_infos;
use super::infos::info_document;
use super::tables::parse_csv;
use crate::config::{Config, GridFrame};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;

/// The keys every info holds (FORMAT.md, "Info files").
const INFO_KEYS: [&str; 15] = [
    "token",
    "scene_token",
    "frame_idx",
    "timestamp",
    "scene_type",
    "lighting",
    "lidar_path",
    "occ_path",
    "occ3d_path",
    "lidar2grid",
    "lidar2ego_translation",
    "lidar2ego_rotation",
    "ego2global_translation",
    "ego2global_rotation",
    "cams",
];

/// A JSON array of `n` numbers.
fn is_numbers(v: &Value, n: usize) -> bool {
    v.as_array()
        .is_some_and(|a| a.len() == n && a.iter().all(Value::is_number))
}

/// A JSON 3x3 of numbers.
fn is_3x3(v: &Value) -> bool {
    v.as_array()
        .is_some_and(|rows| rows.len() == 3 && rows.iter().all(|r| is_numbers(r, 3)))
}

/// The contract's keys and types of one info; the first problem found.
fn check_keys(info: &Value) -> Result<(), String> {
    if let Some(k) = INFO_KEYS.iter().find(|k| info.get(**k).is_none()) {
        return Err(format!("lacks '{k}'"));
    }
    if !info["timestamp"].is_i64() {
        return Err(format!(
            "timestamp {} is not an integer (microseconds)",
            info["timestamp"]
        ));
    }
    let rows4 = info["lidar2grid"].as_array();
    if !rows4.is_some_and(|r| r.len() == 4 && r.iter().all(|row| is_numbers(row, 4))) {
        return Err("lidar2grid is not a 4x4 of numbers".into());
    }
    for (key, n) in [
        ("lidar2ego_translation", 3),
        ("lidar2ego_rotation", 4),
        ("ego2global_translation", 3),
        ("ego2global_rotation", 4),
    ] {
        if !is_numbers(&info[key], n) {
            return Err(format!("{key} is not {n} numbers"));
        }
    }
    for cam in ["PAL", "THERMAL", "POLAR"] {
        let c = &info["cams"][cam];
        let bad = |what: &str| Err(format!("cams.{cam}.{what}"));
        if !c.is_object() {
            return bad("missing");
        }
        if c["type"].as_str() != Some(cam) {
            return bad("type is not the camera's name");
        }
        if !c["timestamp"].is_i64() {
            return bad("timestamp is not an integer");
        }
        if !is_3x3(&c["sensor2lidar_rotation"]) || !is_numbers(&c["sensor2lidar_translation"], 3) {
            return bad("sensor2lidar_rotation / _translation are not a 3x3 and 3 numbers");
        }
        if cam == "PAL" {
            if !c["cam_intrinsic"].is_null() || !c["ocam"].is_object() || !c["raw_path"].is_string()
            {
                return bad("cam_intrinsic must be null, with ocam and raw_path given");
            }
        } else if !is_3x3(&c["cam_intrinsic"]) || !is_numbers(&c["distortion"], 5) {
            return bad("cam_intrinsic / distortion are not a 3x3 and 5 numbers");
        }
    }
    Ok(())
}

/// ego2global x lidar2ego of an info equals world_from_lidar in poses.csv,
/// and its lidar2grid is the grid's frame from that pose (docs/FORMAT.md:
/// the identity, or for the gravity grid Rz(-yaw) R without translation).
fn pose_matches_poses_csv(
    out: &Path,
    info: &serde_json::Value,
    grid_frame: GridFrame,
) -> Result<(), String> {
    let seq = info["scene_token"].as_str().ok_or("no scene_token")?;
    let k = info["frame_idx"].as_u64().ok_or("no frame_idx")? as usize;
    let text = std::fs::read_to_string(out.join(format!("sequences/{seq}/poses.csv")))
        .map_err(|e| format!("poses.csv: {e}"))?;
    let (_, rows) = parse_csv(&text)?;
    let r = rows
        .get(k)
        .ok_or_else(|| format!("frame {k} not in poses.csv"))?;
    let v3 = |v: &serde_json::Value| {
        glam::Vec3::new(
            v[0].as_f64().unwrap_or(f64::NAN) as f32,
            v[1].as_f64().unwrap_or(f64::NAN) as f32,
            v[2].as_f64().unwrap_or(f64::NAN) as f32,
        )
    };
    let q = |v: &serde_json::Value| {
        glam::Quat::from_xyzw(
            v[1].as_f64().unwrap_or(0.0) as f32,
            v[2].as_f64().unwrap_or(0.0) as f32,
            v[3].as_f64().unwrap_or(0.0) as f32,
            v[0].as_f64().unwrap_or(1.0) as f32,
        )
    };
    let world_from_base = glam::Affine3A::from_rotation_translation(
        q(&info["ego2global_rotation"]),
        v3(&info["ego2global_translation"]),
    );
    let base_from_lidar = glam::Affine3A::from_rotation_translation(
        q(&info["lidar2ego_rotation"]),
        v3(&info["lidar2ego_translation"]),
    );
    let wl = world_from_base * base_from_lidar;
    let t = glam::Vec3::new(r[2] as f32, r[3] as f32, r[4] as f32);
    let rot = glam::Quat::from_xyzw(r[6] as f32, r[7] as f32, r[8] as f32, r[5] as f32);
    let got_t: glam::Vec3 = wl.translation.into();
    let got_r = glam::Quat::from_mat3(&glam::Mat3::from(wl.matrix3));
    if got_t.distance(t) > 1e-3 || got_r.dot(rot).abs() < 1.0 - 1e-5 {
        return Err(format!(
            "ego2global x lidar2ego disagrees with poses.csv frame {k}"
        ));
    }
    let want = glam::Mat4::from(super::index::grid_from_lidar(
        &glam::Affine3A::from_rotation_translation(rot.normalize(), t),
        grid_frame,
    ));
    let got = &info["lidar2grid"];
    let off = (0..4)
        .flat_map(|i| (0..4).map(move |j| (i, j)))
        .map(|(i, j)| {
            let g = got[i][j].as_f64().unwrap_or(f64::NAN) as f32;
            (g - want.row(i)[j]).abs()
        })
        .fold(
            0.0f32,
            |a, b| if b.is_nan() { f32::INFINITY } else { a.max(b) },
        );
    if off > 1e-4 {
        return Err(format!(
            "lidar2grid is not the {} grid's frame from poses.csv frame {k} (off by {off})",
            match grid_frame {
                GridFrame::Lidar => "lidar",
                GridFrame::Gravity => "gravity",
            }
        ));
    }
    Ok(())
}

/// Checks both splits' info files (pickle and JSON twin).
pub fn check_infos(out: &Path, cfg: &Config) -> Vec<String> {
    let mut p = Vec::new();
    let rebuilt = split_infos(out, cfg);
    if let Err(e) = &rebuilt {
        p.push(format!(
            "infos: cannot be rebuilt from the sequences' files: {e:#}"
        ));
    }
    let mut listed = BTreeSet::new();
    for (s, split) in ["train", "val"].into_iter().enumerate() {
        let pkl = format!("infos/kennel_infos_{split}.pkl");
        let js = format!("infos/kennel_infos_{split}.json");
        let (Ok(a), Ok(b)) = (std::fs::read(out.join(&pkl)), std::fs::read(out.join(&js))) else {
            continue;
        };
        let Ok(vj) = serde_json::from_slice::<Value>(&b) else {
            continue;
        };
        // the pickle is the pickle of its twin, byte for byte
        if crate::dataset::pickle::to_pickle(&vj) != a {
            p.push(format!("{pkl}: content differs from its JSON twin {js} (or is not in kennel's pickle form, matrices as numpy arrays: `kennel index` rewrites both)"));
        }
        if !vj["metadata"]["version"]
            .as_str()
            .is_some_and(|v| v.starts_with("kennel-"))
        {
            p.push(format!("{js}: metadata.version is not 'kennel-<version>'"));
        }
        let infos = vj["infos"].as_array().cloned().unwrap_or_default();
        let mut last = i64::MIN;
        for info in &infos {
            let token = &info["token"];
            let key = (
                info["scene_token"].as_str().unwrap_or("").to_string(),
                info["frame_idx"].as_u64().unwrap_or(u64::MAX),
            );
            if !listed.insert(key.clone()) {
                p.push(format!("{js}: {token} listed twice"));
            }
            if let Err(e) = check_keys(info) {
                p.push(format!("{js}: {token} {e}"));
                continue;
            }
            if let Err(e) = pose_matches_poses_csv(out, info, cfg.dataset.grid_frame) {
                p.push(format!("{js}: {token} {e}"));
            }
            let ts = info["timestamp"].as_i64().unwrap_or(i64::MIN);
            if ts < last {
                p.push(format!("{js}: infos not sorted by timestamp at {token}"));
            }
            last = ts;
            let paths = ["lidar_path", "occ_path", "occ3d_path"]
                .map(|k| (k.to_string(), &info[k]))
                .into_iter()
                .chain(
                    ["PAL", "THERMAL", "POLAR"]
                        .map(|c| (format!("cams.{c}.data_path"), &info["cams"][c]["data_path"])),
                )
                .chain(std::iter::once((
                    "cams.PAL.raw_path".to_string(),
                    &info["cams"]["PAL"]["raw_path"],
                )));
            for (key, rel) in paths {
                if !rel.as_str().is_some_and(|r| out.join(r).is_file()) {
                    p.push(format!("{js}: {token} {key} points to no file"));
                }
            }
            let want_split = (0..cfg.dataset.sequences)
                .find(|&i| cfg.sequence_name(i) == key.0)
                .map(|i| if cfg.is_val(i) { "val" } else { "train" });
            if want_split.is_some_and(|w| w != split) {
                p.push(format!(
                    "{js}: {token} belongs to the {} split",
                    want_split.unwrap_or("")
                ));
            }
        }
        if let Ok(r) = &rebuilt {
            let want = info_document(if s == 0 { r.0.clone() } else { r.1.clone() });
            if vj["infos"] != want["infos"] {
                let at = infos
                    .iter()
                    .zip(want["infos"].as_array().into_iter().flatten())
                    .find(|(a, b)| a != b)
                    .map(|(a, _)| a["token"].to_string())
                    .unwrap_or_else(|| "the count".into());
                p.push(format!(
                    "{js}: differs from the infos of the sequences' poses.csv and calib.json (first at {at})"
                ));
            }
        }
    }
    // one info per keyframe: frames 0, stride, 2 stride, ... of every sequence
    let stride = cfg.dataset.keyframe_stride as u64;
    let want: BTreeSet<(String, u64)> = (0..cfg.dataset.sequences)
        .flat_map(|i| {
            (0..cfg.dataset.frames as u64)
                .step_by(stride as usize)
                .map(move |k| (cfg.sequence_name(i), k))
        })
        .collect();
    if let Some((seq, k)) = want.difference(&listed).next() {
        p.push(format!(
            "infos: keyframe {k} of {seq} not listed ({} of the dataset's {} keyframes missing)",
            want.difference(&listed).count(),
            want.len()
        ));
    }
    if let Some((seq, k)) = listed.difference(&want).next() {
        p.push(format!(
            "infos: frame {k} of {seq} listed but not a keyframe (stride {stride})"
        ));
    }
    p
}
