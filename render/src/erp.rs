//! The unfolded equirectangular strip of RIG.md: 4096 x 512, latitude -39 .. +6
//! deg in the OCam frame (elevation +39 .. -6 deg in the LiDAR frame).

use glam::DVec3;

/// Full-resolution strip size (width, height).
pub const ERP_SIZE: (u32, u32) = (4096, 512);
/// OCam-frame latitude of row 0 (deg).
pub const ERP_LAT0_DEG: f64 = -39.0;
/// Latitude span of the strip (deg).
pub const ERP_LAT_SPAN_DEG: f64 = 45.0;

/// The strip geometry at some size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErpStrip {
    pub width: u32,
    pub height: u32,
}

impl ErpStrip {
    /// The strip at `1/divisor` of the full size.
    pub fn new(divisor: u32) -> ErpStrip {
        ErpStrip {
            width: ERP_SIZE.0 / divisor,
            height: ERP_SIZE.1 / divisor,
        }
    }

    /// Degrees of latitude per row.
    pub fn deg_per_row(&self) -> f64 {
        ERP_LAT_SPAN_DEG / self.height as f64
    }

    /// RIG.md: `lat = -39 + 45 y / H`, `lon = 180 - 360 x / W` (deg), for pixel
    /// coordinates (x, y) (which may be fractional or outside the strip).
    pub fn lat_lon_deg(&self, x: f64, y: f64) -> (f64, f64) {
        (
            ERP_LAT0_DEG + ERP_LAT_SPAN_DEG * y / self.height as f64,
            180.0 - 360.0 * x / self.width as f64,
        )
    }

    /// The OCam-frame unit direction of pixel (x, y): (cos lat cos lon, cos lat sin lon, sin lat).
    pub fn direction(&self, x: f64, y: f64) -> DVec3 {
        let (lat, lon) = self.lat_lon_deg(x, y);
        let (lat, lon) = (lat.to_radians(), lon.to_radians());
        DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin())
    }

    /// Inverse of [`ErpStrip::direction`]: fractional (x, y), x in [0, W).
    pub fn pixel(&self, dir: DVec3) -> (f64, f64) {
        let lat = dir
            .z
            .atan2((dir.x * dir.x + dir.y * dir.y).sqrt())
            .to_degrees();
        let lon = dir.y.atan2(dir.x).to_degrees();
        let x = ((180.0 - lon) / 360.0 * self.width as f64).rem_euclid(self.width as f64);
        let y = (lat - ERP_LAT0_DEG) / ERP_LAT_SPAN_DEG * self.height as f64;
        (x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_to_direction_is_exact() {
        let s = ErpStrip::new(1);
        // centre column looks along +x (lon 0), row 0 is lat -39
        let d = s.direction(2048.0, 0.0);
        let lat = -39f64.to_radians();
        assert!((d - DVec3::new(lat.cos(), 0.0, lat.sin())).length() < 1e-12);
        // x = 1024 is lon 90 deg: +y
        let d = s.direction(1024.0, 512.0 * 39.0 / 45.0);
        assert!((d - DVec3::Y).length() < 1e-12);
        for (x, y) in [(0.5, 0.5), (100.25, 300.0), (4095.5, 511.5)] {
            let (x2, y2) = s.pixel(s.direction(x, y));
            assert!(
                (x - x2).abs() < 1e-9 && (y - y2).abs() < 1e-9,
                "{x},{y} -> {x2},{y2}"
            );
        }
    }
}
