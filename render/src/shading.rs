//! Visible-light shading shared by the PAL and polarization cameras: sun and
//! sky by day, lamps and emissive surfaces by night; exposure and noise.

use crate::gbuffer::GSample;
use glam::Vec3;
use kennel_scenes::lighting::SceneLighting;
use kennel_scenes::material::material;
use kennel_scenes::rng::hash_normal3_fast;
use std::sync::OnceLock;

pub use crate::surface_texture::texture;

/// Linear RGB radiance of the sky seen along `dir_world`.
pub fn sky_radiance(l: &SceneLighting, dir_world: Vec3) -> Vec3 {
    let up = dir_world.z.clamp(-1.0, 1.0);
    let horizon = l.sky_radiance_rgb * Vec3::new(1.25, 1.1, 0.95);
    horizon.lerp(l.sky_radiance_rgb, up.max(0.0).sqrt())
}

pub use kennel_scenes::float::floor_i32;

/// Radiance (linear RGB) leaving a surface towards the camera, by kind:
/// only the reflected parts are polarized.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceRadiance {
    pub diffuse: Vec3,
    /// The specular part that mirrors the sky (polarized by day).
    pub specular_sky: Vec3,
    /// The specular part from the sun and the lamps (unpolarized sources).
    pub specular_glints: Vec3,
    /// Light the surface emits itself (lit windows and lamp heads at night).
    pub emitted: Vec3,
}

impl SurfaceRadiance {
    /// All of it.
    pub fn total(&self) -> Vec3 {
        self.diffuse + self.specular_sky + self.specular_glints + self.emitted
    }
}

/// The radiance a sample sends towards the camera; zero for sky.
pub fn surface_radiance(l: &SceneLighting, s: &GSample, origin_m: Vec3) -> SurfaceRadiance {
    let Some(surf) = s.surface else {
        return SurfaceRadiance::default();
    };
    let m = material(surf.material);
    let p = origin_m + s.dir_world * s.range_m;
    let n = s.normal_world;
    let albedo = Vec3::from_array(m.albedo_rgb) * (1.0 + m.texture_amplitude * texture(p));
    let mut irradiance = l.sky_irradiance_rgb * (0.6 + 0.4 * n.z);
    if s.sun_visible {
        irradiance += l.sun_irradiance_rgb * n.dot(l.sun_direction).max(0.0);
    }
    irradiance += s.lamp_irradiance_rgb.unpack();
    let mirror = mirror(s.dir_world, n);
    // the sun's and the lamps' specular highlights
    let mut glints = s.lamp_glint_rgb.unpack();
    if s.sun_visible {
        glints += l.sun_irradiance_rgb * glint_of_mirror(n, mirror, l.sun_direction, m.roughness);
    }
    let emitted = match l.lighting {
        kennel_scenes::Lighting::Night => Vec3::from_array(m.night_emission_rgb),
        kennel_scenes::Lighting::Day => Vec3::ZERO,
    };
    // the specular part reflects by Fresnel's law at the viewing angle: a
    // window mirrors 4 % of the sky head-on and most of it at grazing
    let specular = m.specular_fraction
        * fresnel_reflectance(n.dot(-s.dir_world).clamp(0.0, 1.0), m.refractive_index);
    SurfaceRadiance {
        diffuse: albedo * irradiance * (1.0 - m.specular_fraction),
        specular_sky: sky_radiance(l, mirror) * specular,
        specular_glints: glints * specular,
        emitted,
    }
}

/// Fresnel's reflectance of unpolarized light, (R_s + R_p) / 2, at a smooth
/// dielectric of refractive index `index` seen at incidence cosine `cos_i`
/// (from air): (n - 1)^2 / (n + 1)^2 head-on (0.043 for glass at 1.52),
/// 1 at grazing incidence.
///
/// From [`fresnel_amplitudes`]: one square root and one division over the
/// common denominator (the three divisions of the textbook form were 4 %
/// of a frame's cycles).
#[inline]
pub fn fresnel_reflectance(cos_i: f32, index: f32) -> f32 {
    let ((s_num, s_den), (p_num, p_den)) = fresnel_amplitudes(cos_i, index);
    let (s_den2, p_den2) = (s_den * s_den, p_den * p_den);
    0.5 * (s_num * s_num * p_den2 + p_num * p_num * s_den2) / (s_den2 * p_den2)
}

/// Fresnel's amplitude coefficients at a smooth dielectric of refractive
/// index `index` seen at incidence cosine `c` (from air), as (numerator,
/// denominator) pairs without a division: with g = n cos_t =
/// sqrt(n^2 - 1 + c^2) (Snell's law), r_s = (c - g) / (c + g) and
/// r_p = (n^2 c - g) / (n^2 c + g) (the textbook (n c - cos_t) /
/// (n c + cos_t), both times n).
#[inline]
pub fn fresnel_amplitudes(c: f32, index: f32) -> ((f32, f32), (f32, f32)) {
    let k = index * index;
    let g = (k - 1.0 + c * c).max(0.0).sqrt();
    ((c - g, c + g), (k * c - g, k * c + g))
}

/// The view ray `view_dir` mirrored at a surface of unit normal `n`.
#[inline]
pub fn mirror(view_dir: Vec3, n: Vec3) -> Vec3 {
    view_dir - 2.0 * view_dir.dot(n) * n
}

/// Specular lobe exponent of a material roughness (0 mirror, 1 matte): the
/// Blinn-Phong exponent of a Beckmann slope of that roughness, 2 / r^2 - 2
/// (Walter et al., EGSR 2007), within 1 .. 2000.
pub fn lobe_exponent(roughness: f32) -> f32 {
    let r = roughness.max(0.03);
    (2.0 / (r * r) - 2.0).clamp(1.0, 2000.0)
}

/// The specular radiance a unit irradiance from direction `to_light`
/// (unit, towards the light) sends along the view ray `view_dir` (unit, camera
/// to surface) off a surface with normal `n` facing the camera: a normalized
/// Phong lobe (m + 2) / (2 pi) cos^m around the mirror direction, times the
/// light's cosine on the surface; zero when the light is behind it.
pub fn glint(n: Vec3, view_dir: Vec3, to_light: Vec3, roughness: f32) -> f32 {
    glint_of_mirror(n, mirror(view_dir, n), to_light, roughness)
}

/// [`glint`] from the view ray's mirror direction `mirror` at `n`, for
/// callers that have it.
#[inline]
pub fn glint_of_mirror(n: Vec3, mirror: Vec3, to_light: Vec3, roughness: f32) -> f32 {
    let cos_i = n.dot(to_light);
    if cos_i <= 0.0 {
        return 0.0;
    }
    let c = mirror.dot(to_light);
    if c <= 0.0 {
        return 0.0;
    }
    let m = lobe_exponent(roughness);
    // matte materials (roughness above 0.82) have m = 1, where c^m = c
    // exactly: no powf for most of a scene's pixels
    let lobe = if m == 1.0 { c } else { c.powf(m) };
    (m + 2.0) / std::f32::consts::TAU * lobe * cos_i
}

/// Camera exposure: linear radiance to [0, 1] before the tone curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exposure {
    pub gain: f32,
    /// Read noise, 1 sigma, in 8-bit codes.
    pub read_noise: f32,
    /// Shot-noise factor: sigma^2 = shot * code.
    pub shot: f32,
}

impl Exposure {
    /// Auto-exposure setting of a lighting condition.
    pub fn for_lighting(l: &SceneLighting) -> Exposure {
        match l.lighting {
            kennel_scenes::Lighting::Day => Exposure {
                gain: 1.4,
                read_noise: 1.0,
                shot: 0.25,
            },
            kennel_scenes::Lighting::Night => Exposure {
                gain: 4.0,
                read_noise: 2.5,
                shot: 0.5,
            },
        }
    }

    /// Linear radiance to an sRGB-like 8-bit code with noise keyed by `key`:
    /// the tone curve, then read and shot noise, rounded to the nearest code.
    ///
    /// Written lane by lane over the three channels (the compiler packs the
    /// arithmetic and the square roots), with float-to-integer steps by the
    /// 2^23 rounding trick instead of Rust's saturating casts, each of which
    /// costs seven instructions and two branches.
    #[inline]
    pub fn encode(&self, radiance: Vec3, key: u64) -> [u8; 3] {
        let n = hash_normal3_fast(key);
        let noise = [n[0], n[1], n[2], 0.0];
        let linear = [radiance.x, radiance.y, radiance.z, 0.0];
        let table = tone_table();
        let mut v = [0.0f32; 4];
        for c in 0..3 {
            v[c] = tone_from(table, linear[c] * self.gain);
        }
        let read2 = self.read_noise * self.read_noise;
        let mut code = [0u8; 4];
        for c in 0..4 {
            let sigma = (read2 + self.shot * v[c]).sqrt();
            code[c] = round_to_u8(v[c] + sigma * noise[c]);
        }
        [code[0], code[1], code[2]]
    }
}

/// 2^23: adding it to a float in [0, 2^23) rounds it to an integer (to the
/// nearest, ties to even) held in the low mantissa bits.
const ROUNDER: f32 = 8_388_608.0;

/// `x` clamped to 0 ..= 255 and rounded to the nearest integer (ties to even).
#[inline(always)]
pub(crate) fn round_to_u8(x: f32) -> u8 {
    let x = if x > 0.0 { x } else { 0.0 };
    let x = if x < 255.0 { x } else { 255.0 };
    (x + ROUNDER).to_bits() as u8
}

/// Entries of the tone-curve table over linear [0, 1].
const TONE_TABLE_LEN: usize = 4096;

/// The display tone curve v^(1/2.2) * 255, by table with linear interpolation
/// (max error below 0.01 codes above the first table cell).
pub fn tone_curve(v: f32) -> f32 {
    tone_from(tone_table(), v)
}

/// The tone curve's table, built on first use.
#[inline]
fn tone_table() -> &'static [f32; TONE_TABLE_LEN + 1] {
    static TABLE: OnceLock<[f32; TONE_TABLE_LEN + 1]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| (i as f32 / TONE_TABLE_LEN as f32).powf(1.0 / 2.2) * 255.0)
    })
}

/// [`tone_curve`] from its table `t` (fetched once per pixel, not per channel);
/// `v` is clamped to [0, 1].
#[inline(always)]
fn tone_from(t: &[f32; TONE_TABLE_LEN + 1], v: f32) -> f32 {
    let u = v * TONE_TABLE_LEN as f32;
    let u = if u > 0.0 { u } else { 0.0 };
    let u = if u < TONE_TABLE_LEN as f32 {
        u
    } else {
        TONE_TABLE_LEN as f32
    };
    // floor(u) as the rounding of u - 0.5; at an integer u this may give
    // u - 1 with weight 1 on the next entry, the same value
    let below = if u > 0.5 { u - 0.5 } else { 0.0 };
    let i = (((below + ROUNDER).to_bits() & 0x7F_FFFF) as usize).min(TONE_TABLE_LEN - 1);
    let f = u - i as f32;
    t[i] + (t[i + 1] - t[i]) * f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_reflectance_head_on_at_brewster_and_grazing() {
        // head-on (n - 1)^2 / (n + 1)^2
        let n = 1.52f32;
        let r0 = ((n - 1.0) / (n + 1.0)).powi(2);
        assert!((fresnel_reflectance(1.0, n) - r0).abs() < 1e-6);
        assert!((r0 - 0.0426).abs() < 1e-4);
        // at Brewster's angle R_p = 0 and R_s = sin^2(i - t), i + t = 90 deg
        let i = 1.5f32.atan();
        let rs = (2.0 * i - std::f32::consts::FRAC_PI_2).sin().powi(2);
        assert!((fresnel_reflectance(i.cos(), 1.5) - 0.5 * rs).abs() < 1e-5);
        // grazing: everything; rising in between
        assert!((fresnel_reflectance(0.0, n) - 1.0).abs() < 1e-6);
        let r: Vec<f32> = (0..=10)
            .map(|k| fresnel_reflectance(1.0 - k as f32 / 10.0, n))
            .collect();
        assert!(r.windows(2).all(|w| w[1] > w[0]), "{r:?}");
        // and the polarization module's specular DoLP is (R_s - R_p) / (R_s + R_p) of it
        let c = 60f32.to_radians().cos();
        let t = ((1.0 - c * c) / (n * n)).sqrt().asin().cos();
        let (rs, rp) = (
            ((c - n * t) / (c + n * t)).powi(2),
            ((n * c - t) / (n * c + t)).powi(2),
        );
        assert!((fresnel_reflectance(c, n) - 0.5 * (rs + rp)).abs() < 1e-6);
        let dolp = crate::polar::specular_dolp_cos(n as f64, c as f64) as f32;
        assert!(((rs - rp) / (rs + rp) - dolp).abs() < 1e-4, "{dolp}");
        // the one-division form against the textbook one in f64, over the
        // cosines and the materials' indices
        for n in [1.4f32, 1.46, 1.49, 1.5, 1.52, 1.55, 1.6, 2.0, 2.5] {
            for k in 0..=200 {
                let c = k as f32 / 200.0;
                let (cd, nd) = (c as f64, n as f64);
                let t = (1.0 - (1.0 - cd * cd) / (nd * nd)).sqrt();
                let rs = (cd - nd * t) / (cd + nd * t);
                let rp = (nd * cd - t) / (nd * cd + t);
                let want = 0.5 * (rs * rs + rp * rp);
                let got = fresnel_reflectance(c, n) as f64;
                assert!(
                    (got - want).abs() < 1e-6,
                    "n {n} cos {c}: {got} against {want}"
                );
            }
        }
    }

    #[test]
    fn glints_peak_at_the_mirror_direction_and_sharpen_with_smoothness() {
        let n = Vec3::Z;
        let sun = Vec3::new(50f32.to_radians().cos(), 0.0, 50f32.to_radians().sin());
        // the camera looks down at the mirror image of the sun
        let view = Vec3::new(sun.x, 0.0, -sun.z);
        let off = Vec3::new(sun.x, 0.8, -sun.z).normalize();
        for roughness in [0.1f32, 0.3] {
            let (at, aside) = (
                glint(n, view, sun, roughness),
                glint(n, off, sun, roughness),
            );
            assert!(at > 10.0 * aside, "{roughness}: {at} vs {aside}");
            // on the mirror direction: (m + 2) / 2 pi times cos(incidence)
            let m = lobe_exponent(roughness);
            let want = (m + 2.0) / std::f32::consts::TAU * sun.z;
            assert!((at - want).abs() < 1e-3 * want, "{at} vs {want}");
        }
        assert!(glint(n, view, sun, 0.1) > glint(n, view, sun, 0.3));
        // a light below the surface gives none
        assert_eq!(glint(n, view, -sun, 0.1), 0.0);
        assert_eq!(lobe_exponent(1.0), 1.0);
        // a matte lobe (m = 1) skips powf and gives its value to the bit
        let off_mirror = Vec3::new(sun.x, 0.3, -sun.z).normalize();
        let mirror = off_mirror - 2.0 * off_mirror.dot(n) * n;
        let c = mirror.dot(sun);
        let want = 3.0 / std::f32::consts::TAU * c.powf(1.0) * sun.z;
        assert_eq!(glint(n, off_mirror, sun, 0.9).to_bits(), want.to_bits());
        assert_eq!(lobe_exponent(0.0), 2000.0);
    }

    #[test]
    fn texture_range() {
        let (mut lo, mut hi, mut sum) = (f32::MAX, f32::MIN, 0.0f64);
        let n = 20_000;
        for k in 0..n {
            let p = Vec3::new(k as f32 * 0.37, (k % 97) as f32 * 0.11, -(k as f32) * 0.05);
            let v = texture(p);
            (lo, hi, sum) = (lo.min(v), hi.max(v), sum + v as f64);
        }
        // within [-1, 1], spread over most of it, mean near zero
        assert!(lo >= -1.0 && hi <= 1.0 && hi - lo > 1.0, "{lo} {hi}");
        assert!((sum / n as f64).abs() < 0.05, "{}", sum / n as f64);
    }

    #[test]
    fn rounding_to_codes_clamps_and_rounds_to_nearest() {
        for (x, want) in [
            (-3.0f32, 0u8),
            (0.49, 0),
            (0.51, 1),
            (2.5, 2),
            (3.5, 4),
            (127.2, 127),
            (254.6, 255),
            (300.0, 255),
            (f32::NAN, 0),
        ] {
            assert_eq!(round_to_u8(x), want, "{x}");
        }
        // the table lookup at both ends and on its nodes
        let t = tone_table();
        assert_eq!(tone_from(t, 0.0), 0.0);
        assert_eq!(tone_from(t, -1.0), 0.0);
        assert_eq!(tone_from(t, 1.0), 255.0);
        assert_eq!(tone_from(t, 7.0), 255.0);
        for i in [1usize, 17, 2048, 4095] {
            let v = i as f32 / TONE_TABLE_LEN as f32;
            assert!((tone_from(t, v) - t[i]).abs() <= 1e-4 * t[i], "{i}");
        }
    }

    #[test]
    fn encoded_codes_are_the_tone_curve_plus_the_noise_model() {
        // per channel: mean = tone curve (rounding to nearest is unbiased),
        // variance = read^2 + shot * v + 1/12 (the rounding)
        let e = Exposure {
            gain: 1.0,
            read_noise: 2.0,
            shot: 0.5,
        };
        let radiance = Vec3::new(0.02, 0.2, 0.7);
        let n = 100_000u64;
        let codes: Vec<[u8; 3]> = (0..n).map(|k| e.encode(radiance, k)).collect();
        for c in 0..3 {
            let v = tone_curve(radiance[c]);
            let mean = codes.iter().map(|x| x[c] as f64).sum::<f64>() / n as f64;
            let var = codes
                .iter()
                .map(|x| (x[c] as f64 - mean).powi(2))
                .sum::<f64>()
                / n as f64;
            let want_var = (4.0 + 0.5 * v + 1.0 / 12.0) as f64;
            // standard errors: mean sqrt(var / n) < 0.03, variance ~0.5 %
            assert!((mean - v as f64).abs() < 0.05, "{c}: mean {mean} vs {v}");
            assert!(
                (var / want_var - 1.0).abs() < 0.03,
                "{c}: var {var} vs {want_var}"
            );
        }
    }

    #[test]
    fn tone_table_matches_the_power_law() {
        for k in 1..1000 {
            let v = k as f32 / 1000.0;
            let exact = v.powf(1.0 / 2.2) * 255.0;
            assert!(
                (tone_curve(v) - exact).abs() < 0.06,
                "{v}: {} vs {exact}",
                tone_curve(v)
            );
        }
        assert_eq!(tone_curve(0.0), 0.0);
        assert!((tone_curve(1.0) - 255.0).abs() < 1e-3);
    }
}
