//! The rays of the model's feature maps, in the LiDAR frame, from the rig's
//! calibration: what the view transform places its depth bins along.
//!
//! ERP strip (RIG.md): pixel (x, y) looks along OCam-frame (cos lat cos lon,
//! cos lat sin lon, sin lat) with lat = -39 + 45 y / H, lon = 180 - 360 x / W,
//! pixel centres at +0.5; a feature pixel (a, b) of a w x h map over the strip
//! has its centre at x = (a + 0.5) W / w, y = (b + 0.5) H / h. Pinholes: the
//! undistorted ray of the image point at the feature pixel's centre
//! ((a + 0.5) W / w - 0.5, OpenCV pixel centres at integers).

use glam::{DVec3, Vec3};
use kennel_model::view::RayTable;
use kennel_render::erp::ErpStrip;
use kennel_render::pinhole::PinholeModel;
use kennel_render::rig::Extrinsic;

fn table(ext: &Extrinsic, w: usize, h: usize, dir_cam: impl Fn(usize, usize) -> DVec3) -> RayTable {
    let lidar_from_camera = ext.lidar_from_camera();
    let origin = lidar_from_camera.transform_point3(Vec3::ZERO).to_array();
    let mut directions = Vec::with_capacity(w * h);
    for b in 0..h {
        for a in 0..w {
            let d = lidar_from_camera
                .transform_vector3(dir_cam(a, b).as_vec3())
                .normalize();
            directions.push(d.to_array());
        }
    }
    RayTable {
        height: h,
        width: w,
        origins_m: vec![origin; w * h],
        directions,
    }
}

/// Rays of a w x h feature map over the PAL's ERP strip.
pub fn erp_rays(strip: &ErpStrip, pal: &Extrinsic, w: usize, h: usize) -> RayTable {
    let (sx, sy) = (
        strip.width as f64 / w as f64,
        strip.height as f64 / h as f64,
    );
    table(pal, w, h, |a, b| {
        strip.direction((a as f64 + 0.5) * sx, (b as f64 + 0.5) * sy)
    })
}

/// Rays of a w x h feature map over a pinhole camera's image.
pub fn pinhole_rays(model: &PinholeModel, ext: &Extrinsic, w: usize, h: usize) -> RayTable {
    let (sx, sy) = (
        model.width as f64 / w as f64,
        model.height as f64 / h as f64,
    );
    table(ext, w, h, |a, b| {
        model.unproject((a as f64 + 0.5) * sx - 0.5, (b as f64 + 0.5) * sy - 0.5)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_render::rig::Rig;

    fn azimuth_elevation_deg(d: [f32; 3]) -> (f64, f64) {
        let d = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
        (
            d.y.atan2(d.x).to_degrees(),
            d.z.atan2(d.x.hypot(d.y)).to_degrees(),
        )
    }

    #[test]
    fn erp_feature_rays_follow_the_strip_definition() {
        let rig = Rig::panommocc(0.0, 0.0);
        let strip = ErpStrip::new(1);
        let (w, h) = (512, 64);
        let rays = erp_rays(&strip, &rig.pal, w, h);
        // origin: the PAL centre, (7.1, -17.3, 276.5) mm from the LiDAR to within
        // the 0.9 deg residual yaw of the published rotation
        let o = rays.origins_m[0];
        assert!((o[2] - 0.2765).abs() < 1e-4, "{o:?}");
        assert!(
            (o[0] - 0.0071).abs() < 5e-4 && (o[1] + 0.0173).abs() < 5e-4,
            "{o:?}"
        );
        for b in [0, 17, 63] {
            for a in [0, 255, 256, 400] {
                let (az, el) = azimuth_elevation_deg(rays.directions[b * w + a]);
                // LiDAR frame: the top row looks up (+39 deg), the centre column
                // along +x, azimuth rising to the left (columns to the right turn
                // clockwise); the PAL's 0.9 deg residual yaw stays
                let want_el = 39.0 - 45.0 * (b as f64 + 0.5) / h as f64;
                let want_az = 180.0 - 360.0 * (a as f64 + 0.5) / w as f64;
                assert!((el - want_el).abs() < 0.05, "row {b}: {el} vs {want_el}");
                let daz = (az - want_az + 540.0).rem_euclid(360.0) - 180.0;
                assert!(daz.abs() < 1.0, "column {a}: {az} vs {want_az}");
            }
        }
    }

    #[test]
    fn pinhole_feature_rays_reproject_to_their_pixels() {
        let rig = Rig::panommocc(0.0, 0.0);
        let m = PinholeModel::thermal(1);
        let (w, h) = (80, 64);
        let rays = pinhole_rays(&m, &rig.thermal, w, h);
        let camera_from_lidar = rig.thermal.camera_from_lidar();
        for (b, a) in [(0, 0), (31, 40), (63, 79)] {
            let d = Vec3::from(rays.directions[b * w + a]);
            let p = camera_from_lidar.transform_vector3(d).as_dvec3();
            let px = m.project(p).expect("in front");
            let want = ((a as f64 + 0.5) * 8.0 - 0.5, (b as f64 + 0.5) * 8.0 - 0.5);
            assert!(
                (px.x - want.0).abs() < 1e-3 && (px.y - want.1).abs() < 1e-3,
                "{px} vs {want:?}"
            );
        }
        // the thermal camera looks forward: the central ray is close to LiDAR +x
        let (az, el) = azimuth_elevation_deg(rays.directions[32 * w + 40]);
        assert!(az.abs() < 2.0 && el.abs() < 2.0, "{az} {el}");
    }
}
