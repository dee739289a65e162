//! Pinhole cameras with OpenCV (Brown-Conrady k1 k2 p1 p2 k3) distortion:
//! the thermal and polarization cameras of RIG.md.

use glam::{DVec2, DVec3};

/// Intrinsics and distortion. Camera frame: x right, y down, z forward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeModel {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// k1, k2, p1, p2, k3.
    pub dist: [f64; 5],
    pub width: u32,
    pub height: u32,
}

impl PinholeModel {
    /// RIG.md: Guide N-Driver P302B, 640 x 512.
    pub fn thermal(divisor: u32) -> PinholeModel {
        PinholeModel {
            fx: 763.6211,
            fy: 763.2983,
            cx: 325.1241,
            cy: 252.8738,
            dist: [
                -0.37244517,
                0.27642550,
                -0.00012060,
                0.00020928,
                -0.37919069,
            ],
            width: 640,
            height: 512,
        }
        .scaled(divisor)
    }

    /// RIG.md: LUCID TRI050S-QC, 1224 x 1024 per polarizer angle.
    pub fn polar(divisor: u32) -> PinholeModel {
        PinholeModel {
            fx: 1194.22936,
            fy: 1195.22751,
            cx: 611.380487,
            cy: 515.374575,
            dist: [-0.19910687, 0.12378909, 0.0, 0.0, 0.04618786],
            width: 1224,
            height: 1024,
        }
        .scaled(divisor)
    }

    /// The same camera with an image `1/divisor` the size (pixel centres kept aligned).
    pub fn scaled(self, divisor: u32) -> PinholeModel {
        let s = 1.0 / divisor as f64;
        PinholeModel {
            fx: self.fx * s,
            fy: self.fy * s,
            cx: (self.cx + 0.5) * s - 0.5,
            cy: (self.cy + 0.5) * s - 0.5,
            dist: self.dist,
            width: self.width / divisor,
            height: self.height / divisor,
        }
    }

    /// Distorts normalised image coordinates (x, y) = (X/Z, Y/Z).
    pub fn distort(&self, p: DVec2) -> DVec2 {
        let [k1, k2, p1, p2, k3] = self.dist;
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        DVec2::new(
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    /// Projects a camera-frame point to pixel (u, v); `None` behind the camera.
    pub fn project(&self, p_cam: DVec3) -> Option<DVec2> {
        if p_cam.z <= 1e-9 {
            return None;
        }
        let d = self.distort(DVec2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z));
        Some(DVec2::new(self.fx * d.x + self.cx, self.fy * d.y + self.cy))
    }

    /// The unit ray of pixel (u, v), undistorting by Newton iterations.
    pub fn unproject(&self, u: f64, v: f64) -> DVec3 {
        let target = DVec2::new((u - self.cx) / self.fx, (v - self.cy) / self.fy);
        let mut p = target;
        for _ in 0..30 {
            let f = self.distort(p) - target;
            if f.length() < 1e-13 {
                break;
            }
            let h = 1e-7;
            let jx = (self.distort(p + DVec2::new(h, 0.0)) - self.distort(p)) / h;
            let jy = (self.distort(p + DVec2::new(0.0, h)) - self.distort(p)) / h;
            let det = jx.x * jy.y - jy.x * jx.y;
            if det.abs() < 1e-12 {
                break;
            }
            let dx = (f.x * jy.y - jy.x * f.y) / det;
            let dy = (jx.x * f.y - f.x * jx.y) / det;
            p -= DVec2::new(dx, dy);
        }
        DVec3::new(p.x, p.y, 1.0).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_matches_the_formula() {
        let m = PinholeModel::thermal(1);
        let p = DVec3::new(0.3, -0.2, 2.0);
        let (x, y) = (0.15, -0.1);
        let r2: f64 = x * x + y * y;
        let [k1, k2, p1, p2, k3] = m.dist;
        let rad = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
        let xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let uv = m.project(p).unwrap();
        assert!((uv.x - (m.fx * xd + m.cx)).abs() < 1e-12);
        assert!((uv.y - (m.fy * yd + m.cy)).abs() < 1e-12);
        assert!(m.project(DVec3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn unproject_inverts_project_over_the_image() {
        for m in [
            PinholeModel::thermal(1),
            PinholeModel::polar(1),
            PinholeModel::polar(8),
        ] {
            for j in 0..=8 {
                for i in 0..=8 {
                    let u = i as f64 / 8.0 * (m.width - 1) as f64;
                    let v = j as f64 / 8.0 * (m.height - 1) as f64;
                    let ray = m.unproject(u, v);
                    let uv = m.project(ray).unwrap();
                    assert!(
                        (uv.x - u).abs() < 1e-6 && (uv.y - v).abs() < 1e-6,
                        "({u},{v}) -> {uv}"
                    );
                }
            }
        }
    }

    #[test]
    fn field_of_view_matches_rig() {
        let m = PinholeModel::thermal(1);
        let l = m.unproject(-0.5, m.cy);
        let r = m.unproject(m.width as f64 - 0.5, m.cy);
        let hfov = l.angle_between(r).to_degrees();
        // RIG.md: about 45.5 deg horizontal (with the distortion, a little wider than 2 atan(w/2f))
        assert!((40.0..52.0).contains(&hfov), "{hfov}");
    }
}
