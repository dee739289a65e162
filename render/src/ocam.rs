//! The Scaramuzza OCamCalib model of the PAL camera with the refined inverse
//! polynomial of RIG.md (world2cam), inverted numerically for pixel rays.

use glam::DVec3;

/// RIG.md: refined `invpol`, highest order first (14 terms).
pub const PAL_INVPOL: [f64; 14] = [
    395.0050306613264,
    -475.3822698570746,
    539.0021981509099,
    -543.2323113270602,
    397.3812710329673,
    -45.08963164159023,
    -410.51162208057,
    762.0757283388907,
    -226.7233408311719,
    -507.2371732774517,
    -304.8446826108483,
    -115.7829381149004,
    543.7815828679018,
    861.857533719832,
];
/// RIG.md: distortion centre (row, col) in pixels of the 2448 x 2048 image.
pub const PAL_CENTER_ROW_COL: (f64, f64) = (1008.940698648777, 1222.822317971941);
/// RIG.md: affine (c, d, e).
pub const PAL_AFFINE_CDE: (f64, f64, f64) =
    (0.999589708352095, -0.03192391913028807, 0.02985798523335143);
/// Full-resolution raw image size (width, height).
pub const PAL_RAW_SIZE: (u32, u32) = (2448, 2048);

/// Range of theta = atan2(Z, sqrt(X^2 + Y^2)) in which the refined polynomial
/// is physical (RIG.md: about [-45, +25] deg), intersected with the lens field
/// of view (elevation -10 .. +60 deg, i.e. theta -60 .. +10 deg): the valid band.
pub const VALID_THETA_DEG: (f64, f64) = (-45.0, 10.0);

/// An OCam camera. Pixel coordinates are (row, col) with the origin at the
/// centre of the top-left pixel, as in OCamCalib.
#[derive(Clone, Debug, PartialEq)]
pub struct OcamModel {
    /// Inverse polynomial, highest order first (pixels of this image size).
    pub invpol: Vec<f64>,
    pub center_row: f64,
    pub center_col: f64,
    pub c: f64,
    pub d: f64,
    pub e: f64,
    pub width: u32,
    pub height: u32,
}

impl OcamModel {
    /// The real PAL calibration, scaled for an image `1/divisor` of the full size.
    pub fn pal(divisor: u32) -> OcamModel {
        let s = 1.0 / divisor as f64;
        OcamModel {
            invpol: PAL_INVPOL.iter().map(|p| p * s).collect(),
            // pixel centres: full-res coordinate x maps to (x + 0.5) * s - 0.5
            center_row: (PAL_CENTER_ROW_COL.0 + 0.5) * s - 0.5,
            center_col: (PAL_CENTER_ROW_COL.1 + 0.5) * s - 0.5,
            c: PAL_AFFINE_CDE.0,
            d: PAL_AFFINE_CDE.1,
            e: PAL_AFFINE_CDE.2,
            width: PAL_RAW_SIZE.0 / divisor,
            height: PAL_RAW_SIZE.1 / divisor,
        }
    }

    /// rho(theta) by Horner's rule.
    pub fn rho(&self, theta: f64) -> f64 {
        self.invpol.iter().fold(0.0, |acc, &p| acc * theta + p)
    }

    fn drho(&self, theta: f64) -> f64 {
        let n = self.invpol.len();
        self.invpol
            .iter()
            .take(n - 1)
            .enumerate()
            .fold(0.0, |acc, (i, &p)| acc * theta + p * (n - 1 - i) as f64)
    }

    /// world2cam: a direction in the camera frame to (row, col); RIG.md's formulas.
    pub fn world2cam(&self, dir: DVec3) -> (f64, f64) {
        let norm = (dir.x * dir.x + dir.y * dir.y).sqrt();
        if norm < 1e-12 {
            return (self.center_row, self.center_col);
        }
        let theta = dir.z.atan2(norm);
        let rho = self.rho(theta);
        let x = dir.x / norm * rho;
        let y = dir.y / norm * rho;
        let col = self.c * x + self.d * y + self.center_col;
        let row = self.e * x + y + self.center_row;
        (row, col)
    }

    /// cam2world: (row, col) to a unit direction, by inverting the affine map and
    /// solving rho(theta) = r with Newton's method; `None` outside the valid band.
    pub fn cam2world(&self, row: f64, col: f64) -> Option<DVec3> {
        // [col - xc, row - yc] = [[c, d], [e, 1]] [x, y]
        let (u, v) = (col - self.center_col, row - self.center_row);
        let det = self.c - self.d * self.e;
        let x = (u - self.d * v) / det;
        let y = (self.c * v - self.e * u) / det;
        let r = (x * x + y * y).sqrt();
        let (lo, hi) = (
            VALID_THETA_DEG.0.to_radians(),
            VALID_THETA_DEG.1.to_radians(),
        );
        if r < self.rho(lo) || r > self.rho(hi) {
            return None;
        }
        // Newton from the equidistant guess, safeguarded by bisection on [lo, hi]
        let (mut a, mut b) = (lo, hi);
        let mut t = lo + (hi - lo) * (r - self.rho(lo)) / (self.rho(hi) - self.rho(lo));
        for _ in 0..50 {
            let f = self.rho(t) - r;
            if f.abs() < 1e-10 {
                break;
            }
            if f > 0.0 {
                b = t;
            } else {
                a = t;
            }
            let step = t - f / self.drho(t);
            t = if step > a && step < b {
                step
            } else {
                0.5 * (a + b)
            };
        }
        let (ct, st) = (t.cos(), t.sin());
        let (ex, ey) = if r > 1e-12 {
            (x / r, y / r)
        } else {
            (1.0, 0.0)
        };
        Some(DVec3::new(ex * ct, ey * ct, st))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_direction_lands_where_the_formula_says() {
        let m = OcamModel::pal(1);
        // horizontal direction along camera +x: theta = 0, rho = invpol[13]
        let (row, col) = m.world2cam(DVec3::new(1.0, 0.0, 0.0));
        let rho0 = PAL_INVPOL[13];
        assert!((col - (m.c * rho0 + PAL_CENTER_ROW_COL.1)).abs() < 1e-9);
        assert!((row - (m.e * rho0 + PAL_CENTER_ROW_COL.0)).abs() < 1e-9);
        // a direction 30 deg below the horizontal plane of the camera (theta = -30 deg)
        let t = -30f64.to_radians();
        let (row, col) = m.world2cam(DVec3::new(0.0, t.cos(), t.sin()));
        let rho = m.rho(t);
        assert!((col - (m.d * rho + PAL_CENTER_ROW_COL.1)).abs() < 1e-9);
        assert!((row - (rho + PAL_CENTER_ROW_COL.0)).abs() < 1e-9);
        // roughly equidistant: rho ~ 572 px/rad * (90 deg - elevation), elevation = -theta
        assert!((rho - 572.0 * (60f64).to_radians()).abs() < 30.0, "{rho}");
        // the pixels RIG.md's formula gives, worked outside kennel (Python,
        // float64, Horner over RIG.md's digits): along +y and along +x
        assert!((col - 1204.399555).abs() < 1e-5 && (row - 1586.024077).abs() < 1e-5);
        let (row, col) = m.world2cam(DVec3::new(t.cos(), 0.0, t.sin()));
        assert!((col - 1799.668924).abs() < 1e-5 && (row - 1026.171246).abs() < 1e-5);
    }

    #[test]
    fn round_trip_under_0_05_px_across_the_band() {
        for div in [1, 8] {
            let m = OcamModel::pal(div);
            let mut worst = 0.0f64;
            for ti in 0..=54 {
                let theta = (-44.5 + ti as f64).to_radians();
                for ai in 0..36 {
                    let az = (ai as f64 * 10.0).to_radians();
                    let dir =
                        DVec3::new(theta.cos() * az.cos(), theta.cos() * az.sin(), theta.sin());
                    let (row, col) = m.world2cam(dir);
                    let back = m.cam2world(row, col).expect("inside the band");
                    let (r2, c2) = m.world2cam(back);
                    worst = worst.max(((row - r2).powi(2) + (col - c2).powi(2)).sqrt());
                    assert!(back.dot(dir) > 1.0 - 1e-7, "dot {}", back.dot(dir));
                }
            }
            assert!(worst < 0.05, "divisor {div}: worst {worst} px");
        }
    }

    #[test]
    fn outside_the_band_is_none() {
        let m = OcamModel::pal(1);
        assert!(m.cam2world(m.center_row, m.center_col).is_none());
        assert!(m.cam2world(0.0, 0.0).is_none());
    }
}
