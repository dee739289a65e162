//! The index step: info files and manifest.jsonl, built from the sequences'
//! journals once every sequence is complete (after one run, or after all shards).

use super::atomic::{sha256_hex, write_atomic, FileRecord};
use super::csv_table::CsvTable;
use super::infos::{info_document, timestamp_us, to_pickle};
use super::journal::read_records;
use super::layout::{frame_file, sequence_files, CONFIG_TOML, DATASET_JSON, INFO_FILES, MANIFEST};
use crate::config::{Config, GridFrame};
use crate::pipeline::frame::{frame_paths, FRAME_PERIOD_S};
use anyhow::{bail, Context, Result};
use glam::{Affine3A, Mat3, Quat, Vec3};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// Every file a complete sequence has (relative to OUT).
pub fn expected_files(cfg: &Config, seq: &str) -> Vec<String> {
    let mut v = sequence_files(seq);
    for k in 0..cfg.dataset.frames {
        v.extend(frame_paths(cfg, seq, k));
    }
    v
}

/// The first file of sequence `seq` that is not journaled with its size on disk.
pub(crate) fn first_missing(out: &Path, cfg: &Config, seq: &str) -> Option<String> {
    let recs = read_records(out, seq);
    expected_files(cfg, seq)
        .into_iter()
        .find(|p| match recs.get(p) {
            Some(r) => std::fs::metadata(out.join(p))
                .map(|m| m.len() != r.bytes)
                .unwrap_or(true),
            None => true,
        })
}

/// True when every sequence of the dataset is complete.
pub fn all_complete(out: &Path, cfg: &Config) -> bool {
    (0..cfg.dataset.sequences).all(|i| first_missing(out, cfg, &cfg.sequence_name(i)).is_none())
}

/// Reads OUT/config.toml.
pub fn dataset_config(out: &Path) -> Result<Config> {
    let p = out.join(CONFIG_TOML);
    let text = std::fs::read_to_string(&p).with_context(|| {
        format!(
            "{} is not a kennel dataset: cannot read {}",
            out.display(),
            p.display()
        )
    })?;
    Config::from_toml(&text, &p.display().to_string())
}

/// Builds the info files and the manifest (`kennel index`).
pub fn build(out: &Path) -> Result<()> {
    let cfg = dataset_config(out)?;
    for i in 0..cfg.dataset.sequences {
        let seq = cfg.sequence_name(i);
        if let Some(p) = first_missing(out, &cfg, &seq) {
            let journal = super::layout::journal_file(&seq);
            let on_disk = std::fs::metadata(out.join(&p)).ok().filter(|m| m.is_file());
            let why = match (on_disk, read_records(out, &seq).get(&p)) {
                (None, _) => format!("{p} missing"),
                (Some(_), None) => format!("{p} is not recorded in {journal}"),
                (Some(m), Some(r)) => format!(
                    "{p} holds {} bytes where {journal} recorded {}",
                    m.len(),
                    r.bytes
                ),
            };
            bail!("sequence {seq} is not complete ({why}); finish every shard (generate --resume) before indexing");
        }
    }
    let (train, val) = split_infos(out, &cfg)?;
    let mut manifest: BTreeMap<String, FileRecord> = BTreeMap::new();
    for (split, infos) in [("train", train), ("val", val)] {
        let doc = info_document(infos);
        let pkl = write_atomic(
            out,
            &format!("infos/kennel_infos_{split}.pkl"),
            &to_pickle(&doc),
        )?;
        let js = write_atomic(
            out,
            &format!("infos/kennel_infos_{split}.json"),
            serde_json::to_string(&doc)?.as_bytes(),
        )?;
        manifest.insert(pkl.path.clone(), pkl);
        manifest.insert(js.path.clone(), js);
    }
    for f in [DATASET_JSON, CONFIG_TOML] {
        let data = std::fs::read(out.join(f))
            .with_context(|| format!("cannot read {}", out.join(f).display()))?;
        manifest.insert(
            f.to_string(),
            FileRecord {
                path: f.to_string(),
                bytes: data.len() as u64,
                sha256: sha256_hex(&data),
            },
        );
    }
    for i in 0..cfg.dataset.sequences {
        let seq = cfg.sequence_name(i);
        let recs = read_records(out, &seq);
        for p in expected_files(&cfg, &seq) {
            let r = recs.get(&p).expect("checked complete").clone();
            manifest.insert(p, r);
        }
    }
    debug_assert!(INFO_FILES.iter().all(|f| manifest.contains_key(*f)));
    let mut text = String::new();
    for r in manifest.values() {
        text.push_str(&serde_json::to_string(r)?);
        text.push('\n');
    }
    write_atomic(out, MANIFEST, text.as_bytes())?;
    Ok(())
}

/// The infos of the train and the val split, built from the sequences'
/// poses.csv and calib.json (what the info files hold).
pub fn split_infos(out: &Path, cfg: &Config) -> Result<(Vec<Value>, Vec<Value>)> {
    let (mut train, mut val) = (Vec::new(), Vec::new());
    for i in 0..cfg.dataset.sequences {
        let infos = sequence_infos(out, cfg, i)?;
        if cfg.is_val(i) {
            val.extend(infos)
        } else {
            train.extend(infos)
        }
    }
    Ok((train, val))
}

fn mat_rows(m: Mat3) -> Value {
    json!([
        m.row(0).to_array(),
        m.row(1).to_array(),
        m.row(2).to_array()
    ])
}

/// `a` as a 4x4 matrix, row by row.
fn rows_4x4(a: &Affine3A) -> Value {
    let m = glam::Mat4::from(*a);
    json!((0..4).map(|r| m.row(r).to_array()).collect::<Vec<_>>())
}

/// grid_from_lidar of a frame whose LiDAR is at `world_from_lidar` (docs/FORMAT.md):
/// the identity for the LiDAR grid; for the gravity grid Rz(-yaw) R, R the
/// LiDAR's rotation and yaw the heading of its +x, without translation.
pub(super) fn grid_from_lidar(world_from_lidar: &Affine3A, frame: GridFrame) -> Affine3A {
    match frame {
        GridFrame::Lidar => Affine3A::IDENTITY,
        GridFrame::Gravity => {
            let fwd = world_from_lidar.transform_vector3(Vec3::X);
            let yaw = fwd.y.atan2(fwd.x);
            Affine3A::from_mat3(Mat3::from_rotation_z(-yaw) * Mat3::from(world_from_lidar.matrix3))
        }
    }
}

fn wxyz(q: Quat) -> Value {
    json!([q.w, q.x, q.y, q.z])
}

/// The infos of the keyframes of sequence `i`, from its poses.csv and calib.json.
fn sequence_infos(out: &Path, cfg: &Config, i: u32) -> Result<Vec<Value>> {
    let seq = cfg.sequence_name(i);
    let dir = out.join("sequences").join(&seq);
    let rows = CsvTable::read(&dir.join("poses.csv"))?.rows;
    let calib: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("calib/calib.json"))?)?;
    let v3 = |v: &Value| -> Vec3 {
        Vec3::new(
            v[0].as_f64().unwrap_or(0.0) as f32,
            v[1].as_f64().unwrap_or(0.0) as f32,
            v[2].as_f64().unwrap_or(0.0) as f32,
        )
    };
    let m3 = |v: &Value| -> Mat3 { Mat3::from_cols(v3(&v[0]), v3(&v[1]), v3(&v[2])).transpose() };
    let bl = &calib["base_from_lidar"];
    let base_from_lidar =
        Affine3A::from_mat3_translation(m3(&bl["matrix3"]), v3(&bl["translation_m"]));
    let lidar_from_base = base_from_lidar.inverse();
    let pal_ext = cfg.dataset.pal_format.ext();
    let latency = cfg.rig.camera_latency_s;
    // the base's pose at the cameras' capture time, where that is not the frame time
    let trace = if latency != 0.0 {
        CsvTable::read(&dir.join("trace.csv"))?.rows
    } else {
        Vec::new()
    };
    let mut infos = Vec::new();
    for k in (0..cfg.dataset.frames).step_by(cfg.dataset.keyframe_stride as usize) {
        let r = rows
            .get(k as usize)
            .filter(|r| r.len() >= 9)
            .with_context(|| {
                format!("{}: no row for frame {k}", dir.join("poses.csv").display())
            })?;
        let t = k as f64 * FRAME_PERIOD_S;
        let world_from_lidar = Affine3A::from_rotation_translation(
            Quat::from_xyzw(r[6] as f32, r[7] as f32, r[8] as f32, r[5] as f32).normalize(),
            Vec3::new(r[2] as f32, r[3] as f32, r[4] as f32),
        );
        let world_from_base = world_from_lidar * lidar_from_base;
        let grid_from_lidar = grid_from_lidar(&world_from_lidar, cfg.dataset.grid_frame);
        let ego_q = Quat::from_mat3(&Mat3::from(world_from_base.matrix3)).normalize();
        let lidar2ego_q = Quat::from_mat3(&Mat3::from(base_from_lidar.matrix3)).normalize();
        let world_from_base_at_capture = if trace.is_empty() {
            world_from_base
        } else {
            trace_pose_at(&trace, t + latency).with_context(|| {
                format!(
                    "{}: no rows around the capture time {:.3} s",
                    dir.join("trace.csv").display(),
                    t + latency
                )
            })?
        };
        let capture_q =
            Quat::from_mat3(&Mat3::from(world_from_base_at_capture.matrix3)).normalize();
        let cam = |key: &str, dir: &str, ext: &str, typ: &str| -> Value {
            let c = &calib[key];
            let e = &c["extrinsic"];
            let lidar_from_cam = Affine3A::from_mat3_translation(
                m3(&e["sensor2lidar_rotation"]),
                v3(&e["sensor2lidar_translation_m"]),
            );
            let base_from_cam = base_from_lidar * lidar_from_cam;
            let rot = Mat3::from(base_from_cam.matrix3);
            let mut v = json!({
                "data_path": frame_file(&seq, dir, k, ext),
                "type": typ,
                "timestamp": timestamp_us(i, t + latency),
                "sensor2lidar_rotation": mat_rows(m3(&e["sensor2lidar_rotation"])),
                "sensor2lidar_translation": e["sensor2lidar_translation_m"].clone(),
                // the 4x4 that SurroundOcc takes in place of the two above
                "lidar2cam": e["camera_from_lidar_4x4_row_major_m"].clone(),
                // mmdet3d / BEVDet's per-camera poses: the camera on the base, and
                // the base at the capture time
                "sensor2ego_translation": Vec3::from(base_from_cam.translation).to_array(),
                // a proper rotation has a quaternion; the PAL's reflection (det -1) has none
                "sensor2ego_rotation": if rot.determinant() > 0.0 {
                    wxyz(Quat::from_mat3(&rot).normalize())
                } else {
                    Value::Null
                },
                "ego2global_translation": Vec3::from(world_from_base_at_capture.translation).to_array(),
                "ego2global_rotation": wxyz(capture_q),
            });
            if key == "pal" {
                v["ocam"] = json!({"invpol_highest_first": c["invpol_highest_first"], "ss": c["ss"], "center_row": c["center_row"], "center_col": c["center_col"], "affine_cde": c["affine_cde"], "width": c["width"], "height": c["height"]});
                v["raw_path"] = json!(frame_file(&seq, "pal", k, pal_ext));
                v["cam_intrinsic"] = Value::Null;
                v["distortion"] = json!([]);
            } else {
                v["cam_intrinsic"] = c["camera"]["intrinsic"].clone();
                v["distortion"] = c["camera"]["distortion"].clone();
            }
            v
        };
        infos.push(json!({
            "token": format!("{seq}_{k:06}"),
            "scene_token": seq,
            "frame_idx": k,
            "timestamp": timestamp_us(i, t),
            "scene_type": cfg.scene_of(i).name(),
            "lighting": cfg.lighting_of(i).name(),
            "lidar_path": frame_file(&seq, "lidar", k, "bin"),
            "occ_path": frame_file(&seq, "occ", k, "npy"),
            "occ3d_path": frame_file(&seq, "occ3d", k, "npz"),
            // kennel's addition: the label grid's frame from the LiDAR's
            // (4x4, row-major; the identity unless grid_frame = "gravity")
            "lidar2grid": rows_4x4(&grid_from_lidar),
            "lidar2ego_translation": glam::Vec3::from(base_from_lidar.translation).to_array(),
            "lidar2ego_rotation": wxyz(lidar2ego_q),
            "ego2global_translation": glam::Vec3::from(world_from_base.translation).to_array(),
            "ego2global_rotation": wxyz(ego_q),
            // mmdet3d's NuScenesDataset reads these: no earlier sweeps listed,
            // no box annotations (empty arrays in the pickle)
            "sweeps": [],
            "gt_boxes": [],
            "gt_names": [],
            "gt_velocity": [],
            "num_lidar_pts": [],
            "num_radar_pts": [],
            "valid_flag": [],
            "cams": {
                "PAL": cam("pal", "pal_erp", pal_ext, "PAL"),
                "THERMAL": cam("thermal", "thermal", "png", "THERMAL"),
                "POLAR": cam("polar", "polar", "png", "POLAR"),
            },
        }));
    }
    Ok(infos)
}

/// world_from_base at `t_s` from trace.csv's rows (t_s, tx, ty, tz, qw, qx,
/// qy, qz, ...): linear in translation and spherical in rotation between the
/// rows either side; None outside the trace.
fn trace_pose_at(rows: &[Vec<f64>], t_s: f64) -> Option<Affine3A> {
    let pose = |r: &Vec<f64>| -> Option<(Vec3, Quat)> {
        let x = |i: usize| r.get(i).map(|&v| v as f32);
        Some((
            Vec3::new(x(1)?, x(2)?, x(3)?),
            Quat::from_xyzw(x(5)?, x(6)?, x(7)?, x(4)?).normalize(),
        ))
    };
    // the rows hold microseconds: a capture time summed in floating point
    // (0.2 + 0.1) may land a hair past the last row
    let t_s = (t_s * 1e6).round() / 1e6;
    let last = rows.last()?.first().copied()?;
    let t_s = if (t_s - last).abs() < 1e-6 { last } else { t_s };
    let after = rows.partition_point(|r| r.first().is_some_and(|&t| t < t_s));
    // the first row's own time has no row before it
    let before = if after == 0 && rows.first()?.first() == Some(&t_s) {
        0
    } else {
        after.checked_sub(1)?
    };
    let (a, b) = (rows.get(before)?, rows.get(after)?);
    let (ta, tb) = (a[0], b[0]);
    let ((pa, qa), (pb, qb)) = (pose(a)?, pose(b)?);
    let f = if tb > ta {
        ((t_s - ta) / (tb - ta)) as f32
    } else {
        0.0
    };
    Some(Affine3A::from_rotation_translation(
        qa.slerp(qb, f),
        pa.lerp(pb, f),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trace_pose_is_interpolated_between_its_rows() {
        // 200 Hz rows: at 0 the base at the origin unrotated, at 0.005 s
        // 1 cm along x and turned 2 deg about z
        let q = Quat::from_rotation_z(2f32.to_radians());
        let rows = vec![
            vec![0.0, 0.0, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0],
            vec![
                0.005, 0.01, 0.0, 0.3, q.w as f64, q.x as f64, q.y as f64, q.z as f64,
            ],
        ];
        let mid = trace_pose_at(&rows, 0.0025).unwrap();
        assert!((Vec3::from(mid.translation) - Vec3::new(0.005, 0.0, 0.3)).length() < 1e-7);
        let (_, rot, _) = mid.to_scale_rotation_translation();
        assert!(rot.angle_between(Quat::from_rotation_z(1f32.to_radians())) < 1e-5);
        // a row's own time gives that row; outside the trace nothing
        let end = trace_pose_at(&rows, 0.005).unwrap();
        assert!((Vec3::from(end.translation).x - 0.01).abs() < 1e-7);
        let start = trace_pose_at(&rows, 0.0).unwrap();
        assert_eq!(Vec3::from(start.translation), Vec3::new(0.0, 0.0, 0.3));
        assert!(trace_pose_at(&rows, -0.001).is_none());
        // a summed capture time a hair past the last row (0.2 + 0.1 > 0.3) is that row
        let rows3 = vec![
            vec![0.2, 0.0, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0],
            vec![0.3, 0.02, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0],
        ];
        let end = trace_pose_at(&rows3, 0.2 + 0.1).unwrap();
        assert!((Vec3::from(end.translation).x - 0.02).abs() < 1e-7);
        assert!(trace_pose_at(&rows, 0.006).is_none());
    }
}
