//! Linear Stokes parameters from the polarization mosaic
//! (PolarizedAngles_0d_45d_90d_135d_BayerRG8: RGBA = I0, I45, I90, I135 per
//! pixel, each pixel under its BayerRG colour filter).

use image::RgbaImage;

/// (S0, S1, S2) of the 2x2 Bayer cell at cell (x, y), summed over its four
/// colour pixels: S0 = (I0 + I45 + I90 + I135) / 2, S1 = I0 - I90, S2 = I45 - I135.
pub fn cell_stokes(im: &RgbaImage, x: u32, y: u32) -> [f32; 3] {
    let mut i = [0f32; 4];
    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let p = im.get_pixel(2 * x + dx, 2 * y + dy).0;
        for a in 0..4 {
            i[a] += p[a] as f32;
        }
    }
    [(i[0] + i[1] + i[2] + i[3]) / 2.0, i[0] - i[2], i[1] - i[3]]
}

/// Degree of linear polarization sqrt(S1^2 + S2^2) / S0, None where S0 is at
/// most `min_s0` (too dark to say).
pub fn dolp(s: [f32; 3], min_s0: f32) -> Option<f32> {
    (s[0] > min_s0).then(|| (s[1] * s[1] + s[2] * s[2]).sqrt() / s[0])
}

/// Angle of linear polarization atan2(S2, S1) / 2 in -pi/2 .. pi/2.
pub fn aolp(s: [f32; 3]) -> f32 {
    s[2].atan2(s[1]) / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stokes_of_known_cells() {
        // fully polarized at 0 deg: I(a) = I cos^2(a): I0 = 100, I45 = 50, I90 = 0, I135 = 50
        let im = RgbaImage::from_pixel(2, 2, image::Rgba([100, 50, 0, 50]));
        let s = cell_stokes(&im, 0, 0);
        assert_eq!(s, [400.0, 400.0, 0.0]);
        assert_eq!(dolp(s, 1.0), Some(1.0));
        assert_eq!(aolp(s), 0.0);
        // unpolarized: every angle the same
        let im = RgbaImage::from_pixel(2, 2, image::Rgba([60, 60, 60, 60]));
        assert_eq!(dolp(cell_stokes(&im, 0, 0), 1.0), Some(0.0));
        // at 45 deg
        let im = RgbaImage::from_pixel(2, 2, image::Rgba([50, 100, 50, 0]));
        let s = cell_stokes(&im, 0, 0);
        assert!((aolp(s) - std::f32::consts::FRAC_PI_4).abs() < 1e-6);
        // dark cells have no DoLP
        assert_eq!(dolp([0.5, 0.1, 0.0], 1.0), None);
    }
}
