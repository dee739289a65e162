//! Reads a sequence's calib/calib.json (docs/FORMAT.md) back into the camera
//! models the rays are built from: camera_from_lidar of the three cameras and
//! the thermal and polarization intrinsics of the written images.

use anyhow::{anyhow, Context, Result};
use glam::{DMat3, DVec3};
use kennel_render::pinhole::PinholeModel;
use kennel_render::rig::Extrinsic;
use serde_json::Value;
use std::path::Path;

/// The calibration the model needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    pub pal: Extrinsic,
    pub thermal: Extrinsic,
    pub polar: Extrinsic,
    pub thermal_model: PinholeModel,
    pub polar_model: PinholeModel,
}

fn f64_at(v: &Value, what: &str) -> Result<f64> {
    v.as_f64().ok_or_else(|| anyhow!("{what} is not a number"))
}

fn vec3(v: &Value, what: &str) -> Result<DVec3> {
    let a = v.as_array().filter(|a| a.len() == 3);
    let a = a.ok_or_else(|| anyhow!("{what} is not 3 numbers"))?;
    Ok(DVec3::new(
        f64_at(&a[0], what)?,
        f64_at(&a[1], what)?,
        f64_at(&a[2], what)?,
    ))
}

/// A 3x3 given as rows.
fn mat3_rows(v: &Value, what: &str) -> Result<DMat3> {
    let rows = v.as_array().filter(|a| a.len() == 3);
    let rows = rows.ok_or_else(|| anyhow!("{what} is not 3 rows"))?;
    let r: Vec<DVec3> = rows.iter().map(|r| vec3(r, what)).collect::<Result<_>>()?;
    Ok(DMat3::from_cols(r[0], r[1], r[2]).transpose())
}

fn extrinsic(cam: &Value, name: &str) -> Result<Extrinsic> {
    let e = &cam["extrinsic"];
    Ok(Extrinsic {
        rotation: mat3_rows(
            &e["camera_from_lidar_rotation"],
            &format!("{name}.extrinsic.camera_from_lidar_rotation"),
        )?,
        translation_m: vec3(
            &e["camera_from_lidar_translation_m"],
            &format!("{name}.extrinsic.camera_from_lidar_translation_m"),
        )?,
    })
}

fn pinhole(cam: &Value, name: &str) -> Result<PinholeModel> {
    let c = &cam["camera"];
    let k = mat3_rows(&c["intrinsic"], &format!("{name}.camera.intrinsic"))?;
    let d = c["distortion"]
        .as_array()
        .filter(|a| a.len() == 5)
        .ok_or_else(|| anyhow!("{name}.camera.distortion is not 5 numbers"))?;
    let mut dist = [0.0; 5];
    for (o, v) in dist.iter_mut().zip(d) {
        *o = f64_at(v, &format!("{name}.camera.distortion"))?;
    }
    let size = |key: &str| {
        c[key]
            .as_u64()
            .ok_or_else(|| anyhow!("{name}.camera.{key} is not an integer"))
    };
    Ok(PinholeModel {
        fx: k.x_axis.x,
        fy: k.y_axis.y,
        cx: k.z_axis.x,
        cy: k.z_axis.y,
        dist,
        width: size("width")? as u32,
        height: size("height")? as u32,
    })
}

impl Calibration {
    /// Parses calib.json text.
    pub fn parse(text: &str) -> Result<Calibration> {
        let v: Value = serde_json::from_str(text)?;
        Ok(Calibration {
            pal: extrinsic(&v["pal"], "pal")?,
            thermal: extrinsic(&v["thermal"], "thermal")?,
            polar: extrinsic(&v["polar"], "polar")?,
            thermal_model: pinhole(&v["thermal"], "thermal")?,
            polar_model: pinhole(&v["polar"], "polar")?,
        })
    }

    /// Reads `path` (a sequence's calib/calib.json).
    pub fn load(path: &Path) -> Result<Calibration> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(&text).with_context(|| format!("{}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::calib::calib_json;
    use kennel_render::ocam::OcamModel;
    use kennel_render::rig::Rig;

    #[test]
    fn calib_json_reads_back_the_rig_it_was_written_from() {
        let rig = Rig::panommocc(30.0, 0.02);
        let (t, p) = (PinholeModel::thermal(2), PinholeModel::polar(2));
        let text = calib_json(&OcamModel::pal(2), &t, &p, &rig).to_string();
        let c = Calibration::parse(&text).unwrap();
        assert_eq!(c.thermal_model, t);
        assert_eq!(c.polar_model, p);
        for (got, want) in [
            (&c.pal, &rig.pal),
            (&c.thermal, &rig.thermal),
            (&c.polar, &rig.polar),
        ] {
            assert!((got.rotation - want.rotation).abs_diff_eq(DMat3::ZERO, 1e-12));
            assert!(got.translation_m.abs_diff_eq(want.translation_m, 1e-12));
        }
        let broken = text.replace("\"distortion\"", "\"distortion_\"");
        let e = Calibration::parse(&broken).unwrap_err().to_string();
        assert!(e.contains("thermal.camera.distortion"), "{e}");
    }
}
