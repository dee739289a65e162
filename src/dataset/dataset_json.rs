//! dataset.json as a config gives it: what `generate` writes and what
//! `validate` compares the written file with, key by key.

use crate::config::Config;
use anyhow::{Context, Result};
use kennel_render::erp::ErpStrip;
use kennel_render::ocam::OcamModel;
use kennel_render::pinhole::PinholeModel;
use kennel_scenes::occupancy::GridSpec;
use kennel_scenes::Class;
use serde_json::{json, Map, Value};

/// The input files the config names (scene assets, the LiDAR pattern), by
/// content, so a changed asset is a different dataset.
pub fn input_hashes(cfg: &Config) -> Result<Map<String, Value>> {
    let mut inputs = Map::new();
    let files = cfg
        .scenes
        .assets
        .iter()
        .map(|a| a.file.clone())
        .chain(std::iter::once(cfg.rig.lidar_pattern_file.clone()).filter(|f| !f.is_empty()));
    for f in files {
        let data = std::fs::read(&f).with_context(|| format!("cannot read input file {f}"))?;
        inputs.insert(
            f,
            json!({"bytes": data.len(), "sha256": super::atomic::sha256_hex(&data)}),
        );
    }
    Ok(inputs)
}

/// dataset.json of `cfg`: version, effective config, seed, classes, grid,
/// sensors (their sizes at the config's resolution), sequences, `inputs`
/// ([`input_hashes`]) and the wgpu path's adapter, whose driver the bytes
/// depend on (so a resume or shard on another one is another dataset).
pub fn of_config(cfg: &Config, inputs: Map<String, Value>, adapter: Option<Value>) -> Value {
    let classes: Vec<_> = std::iter::once(json!({"id": 0, "name": "free", "rgb": [0, 0, 0]}))
        .chain(
            Class::ALL
                .iter()
                .map(|c| json!({"id": c.id(), "name": c.name(), "rgb": c.color_rgb()})),
        )
        .chain(std::iter::once(
            json!({"id": 255, "name": "ignore", "rgb": [255, 255, 255]}),
        ))
        .collect();
    let sequences: Vec<_> = (0..cfg.dataset.sequences)
        .map(|i| json!({"index": i, "name": cfg.sequence_name(i), "scene_type": cfg.scene_of(i).name(), "lighting": cfg.lighting_of(i).name(), "frames": cfg.dataset.frames, "split": if cfg.is_val(i) { "val" } else { "train" }}))
        .collect();
    let g = GridSpec::default();
    let divisor = cfg.rig.resolution_divisor;
    let (raw, strip) = (OcamModel::pal(divisor), ErpStrip::new(divisor));
    let (thermal, polar) = (PinholeModel::thermal(divisor), PinholeModel::polar(divisor));
    let mut v = json!({
        "kennel_version": env!("CARGO_PKG_VERSION"),
        "seed": cfg.dataset.seed,
        "config": serde_json::to_value(cfg).expect("config to json"),
        "classes": classes,
        "grid": {"dims": g.dims, "voxel_m": g.voxel_m, "min_m": g.min_m, "max_m": g.max().to_array(), "order": "C (x, y, z)"},
        "grid_frame": cfg.dataset.grid_frame,
        "lidar_mount_yaw_deg": cfg.rig.lidar_mount_yaw_deg,
        "lidar_forward": format!("base_from_lidar = Rz({0} deg): robot forward is LiDAR +x turned by {1} deg about z; the forward cameras look robot forward", cfg.rig.lidar_mount_yaw_deg,
            // 0 - yaw, not -yaw: a zero mount reads 0, not -0
            0.0 - cfg.rig.lidar_mount_yaw_deg),
        "frame_rate_hz": 10,
        "sensors": {
            "pal": {"raw_size": [raw.width, raw.height], "erp_size": [strip.width, strip.height], "format": cfg.dataset.pal_format.ext()},
            "thermal": {"size": [thermal.width, thermal.height], "raw_unit": "centi-kelvin brightness temperature"},
            "polar": {"size": [polar.width, polar.height], "pixel_format": "PolarizedAngles_0d_45d_90d_135d_BayerRG8"},
            "lidar": {"model": "Livox MID-360 (simulated)", "rays_per_frame": 20000, "returns": "rays without a return are left out", "columns": ["x", "y", "z", "intensity", "dt"]},
        },
        "sequences": sequences,
        "inputs": inputs,
    });
    if let Some(a) = adapter {
        v["renderer_adapter"] = a;
    }
    // the config's f32 values as their own decimals, not widened to f64
    super::json_numbers::tidy_f32(&mut v);
    v
}

/// Where a written dataset.json departs from what its config gives: the
/// paths of the values that differ (`sequences[0].split "val" -> "train"`:
/// written, then the config's). The input hashes and the adapter are taken
/// as written (the files and the machine may be elsewhere), and so are the
/// version and the descriptions for people (an older build's dataset is
/// still its config's).
pub fn differences_from_config(cfg: &Config, written: &Value) -> Vec<String> {
    let inputs = written["inputs"].as_object().cloned().unwrap_or_default();
    let mut want = of_config(cfg, inputs, written.get("renderer_adapter").cloned());
    let mut written = written.clone();
    super::json_numbers::tidy_f32(&mut written);
    // what is taken as written: the version, the inputs (none: an older
    // build's file without them) and the prose no reader parses, which a
    // later build may word otherwise
    for v in [&mut want, &mut written] {
        v["kennel_version"] = Value::Null;
        v["inputs"] = Value::Null;
        for (table, key) in DESCRIPTIONS {
            let t = match table {
                None => Some(&mut *v),
                Some(t) => v.get_mut(*t),
            };
            if let Some(o) = t.and_then(Value::as_object_mut) {
                o.remove(*key);
            }
        }
        if let Some(sensors) = v.get_mut("sensors").and_then(Value::as_object_mut) {
            for (sensor, key) in SENSOR_DESCRIPTIONS {
                if let Some(o) = sensors.get_mut(*sensor).and_then(Value::as_object_mut) {
                    o.remove(*key);
                }
            }
        }
    }
    let mut out = Vec::new();
    walk("", &written, &want, &mut out);
    out
}

/// dataset.json's prose for people, (table, key): not compared.
const DESCRIPTIONS: &[(Option<&str>, &str)] = &[(None, "lidar_forward"), (Some("grid"), "order")];

/// The sensors' prose (sensor, key): not compared.
const SENSOR_DESCRIPTIONS: &[(&str, &str)] = &[
    ("thermal", "raw_unit"),
    ("polar", "pixel_format"),
    ("lidar", "model"),
    ("lidar", "returns"),
];

fn walk(path: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
    let at = |k: &str| match path.is_empty() {
        true => k.to_string(),
        false => format!("{path}.{k}"),
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => walk(&at(k), p, q, out),
                    (p, q) => out.push(format!(
                        "{} {} -> {}",
                        at(k),
                        p.map_or("(none)".into(), Value::to_string),
                        q.map_or("(none)".into(), Value::to_string)
                    )),
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                walk(&format!("{path}[{i}]"), p, q, out);
            }
        }
        (p, q) if p != q => out.push(format!("{path} {p} -> {q}")),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Config {
        Config::from_toml(include_str!("../../configs/tiny.toml"), "tiny.toml").unwrap()
    }

    #[test]
    fn the_written_file_of_a_config_has_no_differences() {
        let cfg = tiny();
        let v = of_config(&cfg, Map::new(), None);
        // as generate writes it and validate reads it back
        let text = serde_json::to_string_pretty(&v).unwrap();
        let back: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(differences_from_config(&cfg, &back), Vec::<String>::new());
        // the sensor sizes are the suite's at the tiny config's divisor
        let d = cfg.rig.resolution_divisor;
        assert_eq!(
            v["sensors"]["polar"]["size"],
            json!([1224 / d, 1024 / d]),
            "{}",
            v["sensors"]
        );
    }

    #[test]
    fn each_changed_value_is_named_by_its_path() {
        let cfg = tiny();
        let good = of_config(&cfg, Map::new(), Some(json!({"name": "gpu"})));
        let changed = |edit: &dyn Fn(&mut Value)| {
            let mut v = good.clone();
            edit(&mut v);
            differences_from_config(&cfg, &v)
        };
        let split = good["sequences"][0]["split"].clone();
        let other = if split == "val" { "train" } else { "val" };
        assert_eq!(
            changed(&|v| v["sequences"][0]["split"] = json!(other)),
            [format!("sequences[0].split \"{other}\" -> {split}")]
        );
        assert_eq!(
            changed(&|v| v["sensors"]["pal"]["format"] = json!("gif")),
            [format!(
                "sensors.pal.format \"gif\" -> {}",
                good["sensors"]["pal"]["format"]
            )]
        );
        assert_eq!(
            changed(&|v| v["lidar_mount_yaw_deg"] = json!(90.0)),
            [format!(
                "lidar_mount_yaw_deg 90.0 -> {}",
                good["lidar_mount_yaw_deg"]
            )]
        );
        let removed = changed(&|v| {
            v.as_object_mut().unwrap().remove("frame_rate_hz");
        });
        assert_eq!(removed, ["frame_rate_hz (none) -> 10"]);
        let fewer = changed(&|v| {
            v["sequences"].as_array_mut().unwrap().pop();
        });
        assert_eq!(fewer.len(), 1, "{fewer:?}");
        assert!(fewer[0].starts_with("sequences ["), "{fewer:?}");
        // the version, the input hashes, the adapter and the prose are taken
        // as written (an older build's file: no inputs, other wording)
        assert!(changed(&|v| {
            v["kennel_version"] = json!("0.0.1");
            v["inputs"] = json!({"a.glb": {"bytes": 1}});
            v["renderer_adapter"] = json!({"name": "other"});
            v["lidar_forward"] = json!("turned by -0 deg");
            v["grid"]["order"] = json!("C");
            v["sensors"]["lidar"]["model"] = json!("MID-360");
            v["sensors"]["polar"]["pixel_format"] = json!("mosaic");
        })
        .is_empty());
        assert!(changed(&|v| {
            v.as_object_mut().unwrap().remove("inputs");
        })
        .is_empty());
        // but not the values readers use beside the prose
        assert_eq!(
            changed(&|v| v["sensors"]["lidar"]["rays_per_frame"] = json!(10000)),
            ["sensors.lidar.rays_per_frame 10000 -> 20000"]
        );
    }
}
