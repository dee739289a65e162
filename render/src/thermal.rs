//! The radiometric thermal camera: surface temperature from the material
//! model, emissivity and reflected sky, band radiance, NETD and fixed-pattern
//! noise, vignetting; 16-bit brightness temperature and 8-bit AGC.

use crate::gbuffer::GSample;
use crate::planck::RadianceTable;
use crate::thermal_sky::SkyRadiance;
use glam::Vec3;
use kennel_scenes::lighting::SceneLighting;
use kennel_scenes::material::material;
use kennel_scenes::rng::hash_normal3_fast;
use kennel_scenes::Lighting;
use rayon::prelude::*;

/// NETD, 1 sigma (K): RIG.md 40-50 mK.
pub const NETD_K: f64 = 0.045;
/// Fixed-pattern noise, 1 sigma (K), constant per sensor: its per-pixel
/// part, and a per-column offset, the stripes a microbolometer's column
/// read-out amplifiers leave after non-uniformity correction (kennel's
/// estimate of the split; together 78 mK, the 80 of one white pattern before).
pub const FPN_K: f64 = 0.06;
pub const FPN_COLUMN_K: f64 = 0.05;
/// Radiance loss at the image corner from vignetting (fraction).
pub const VIGNETTING_AT_CORNER: f64 = 0.03;

/// Surface temperature (K) of a sample: sun-lit (by the sun's incidence) or in
/// shadow.
pub fn surface_temperature_k(l: &SceneLighting, s: &GSample, origin: Vec3) -> f64 {
    let Some(surf) = s.surface else {
        // the zenith's; the sky's radiance by elevation is
        // [`crate::thermal_sky`]'s, which the images use
        return l.sky_temperature_c as f64 + 273.15;
    };
    let m = material(surf.material);
    let t = &m.temperature;
    let c = match l.lighting {
        Lighting::Day => {
            let sun = match s.sun_visible {
                true => s.normal_world.dot(l.sun_direction).max(0.0),
                false => 0.0,
            };
            t.day_shaded_c + (t.day_sunlit_c - t.day_shaded_c) * sun
        }
        Lighting::Night => t.night_c,
    };
    let p = origin + s.dir_world * s.range_m;
    (c + 0.6 * crate::shading::texture(p * 0.5)) as f64 + 273.15
}

/// At-sensor radiance: eps L(T_s) + (1 - eps) L_reflected, the reflection
/// split into the material's specular part (along the mirrored view ray) and
/// its diffuse part (sky and surroundings by the plane's sky view factor).
pub fn at_sensor_radiance(
    table: &RadianceTable,
    l: &SceneLighting,
    s: &GSample,
    origin: Vec3,
) -> f64 {
    at_sensor_radiance_in(table, l, &SkyRadiance::new(table, l), s, origin)
}

/// [`at_sensor_radiance`] with the frame's surroundings looked up once.
fn at_sensor_radiance_in(
    table: &RadianceTable,
    l: &SceneLighting,
    around: &SkyRadiance,
    s: &GSample,
    origin: Vec3,
) -> f64 {
    let Some(surf) = s.surface else {
        return around.along(s.dir_world.z as f64);
    };
    let t_s = surface_temperature_k(l, s, origin);
    let m = material(surf.material);
    let eps = m.emissivity as f64;
    // the diffuse part: the sky over the part of the surface's hemisphere
    // that sees it, the surroundings at air temperature over the rest, each
    // by its cosine (for a uniform sky the plane's view factor (1 + cos
    // tilt) / 2, Liu and Jordan 1960; the sky being warmer low down, a
    // wall's is warmer than a roof's)
    let l_diffuse = around.diffuse_for_plane(s.normal_world.z as f64);
    // the specular part: what the mirrored view ray sees, the sky at its
    // elevation above the horizon (coldest overhead), the surroundings at
    // air temperature below it (a window seen from below mirrors the sky;
    // RIG.md: glass "mirrors the sky")
    let l_mirror = around.along(crate::shading::mirror(s.dir_world, s.normal_world).z as f64);
    let f = m.specular_fraction as f64;
    let l_refl = f * l_mirror + (1.0 - f) * l_diffuse;
    eps * table.radiance(t_s) + (1.0 - eps) * l_refl
}

/// The thermal images of one frame.
#[derive(Debug)]
pub struct ThermalImages {
    /// Brightness temperature in centi-kelvin.
    pub raw_ck: Vec<u16>,
    /// 8-bit AGC image.
    pub agc: Vec<u8>,
}

/// Renders the radiometric images from a G-buffer. `sensor_seed` keys the
/// fixed pattern (constant per sensor), `frame_key` the temporal noise.
pub fn thermal_images(
    table: &RadianceTable,
    l: &SceneLighting,
    g: &crate::gbuffer::GBuffer,
    aa: &crate::antialias::EdgeSamples,
    sensor_seed: u64,
    frame_key: u64,
) -> ThermalImages {
    let (samples, origin, width) = (&g.samples, g.origin_world_m, g.width);
    let around = SkyRadiance::new(table, l);
    let (w, h) = (g.width as f64, g.height as f64);
    let column_offset_k: Vec<f64> = (0..width as usize)
        .map(|x| FPN_COLUMN_K * hash_normal3_fast(column_noise_key(sensor_seed, x))[2] as f64)
        .collect();
    let raw_k: Vec<f64> = samples
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let (x, y) = (i % width as usize, i / width as usize);
            let (u, v) = (x as f64 + 0.5, y as f64 + 0.5);
            let r2 = ((u - w * 0.5) / (w * 0.5)).powi(2) * 0.5
                + ((v - h * 0.5) / (h * 0.5)).powi(2) * 0.5;
            let vignette = 1.0 - VIGNETTING_AT_CORNER * r2;
            let radiance = match aa.of_pixel(i) {
                None => at_sensor_radiance_in(table, l, &around, s, origin),
                Some(sub) => {
                    sub.iter()
                        .map(|x| at_sensor_radiance_in(table, l, &around, x, origin))
                        .sum::<f64>()
                        / sub.len() as f64
                }
            };
            let t = table.brightness_temperature_k(radiance * vignette);
            t + NETD_K * hash_normal3_fast(pixel_noise_key(frame_key, i))[0] as f64
                + FPN_K * hash_normal3_fast(pixel_noise_key(sensor_seed, i))[1] as f64
                + column_offset_k[x]
        })
        .collect();
    let raw_ck = raw_k
        .iter()
        .map(|t| (t * 100.0).round().clamp(0.0, 65535.0) as u16)
        .collect();
    ThermalImages {
        agc: agc(&raw_k),
        raw_ck,
    }
}

/// The noise key of pixel `pixel` (row-major) under a key (the frame's
/// camera key for the temporal noise, the sensor's seed for the fixed pattern).
#[inline]
pub(crate) fn pixel_noise_key(key: u64, pixel: usize) -> u64 {
    key ^ (pixel as u64) << 8
}

/// The noise key of column `x`'s fixed-pattern offset under the sensor's
/// seed: the top bit set, which no pixel key has (their pixel bits are 8..28).
#[inline]
fn column_noise_key(sensor_seed: u64, x: usize) -> u64 {
    sensor_seed ^ (1 << 63) ^ (x as u64) << 8
}

/// Bin width of the AGC histogram (K).
const AGC_BIN_K: f64 = 0.05;
/// Plateau of the AGC histogram, as a multiple of the mean count of occupied bins.
const AGC_PLATEAU: f64 = 3.0;

/// Automatic gain control by plateau histogram equalization, as thermal cores
/// do: counts per 0.05 K bin are clipped at a plateau, their cumulative sum maps
/// temperature to 0..255. Monotone: a warmer pixel never gets a lower code.
pub fn agc(t_k: &[f64]) -> Vec<u8> {
    let (lo, hi) = t_k
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![128; t_k.len()];
    }
    let bins = (((hi - lo) / AGC_BIN_K).ceil() as usize).clamp(1, 1 << 16);
    let bin = |t: f64| (((t - lo) / (hi - lo) * bins as f64) as usize).min(bins - 1);
    let mut hist = vec![0f64; bins];
    for &t in t_k {
        hist[bin(t)] += 1.0;
    }
    let occupied = hist.iter().filter(|&&c| c > 0.0).count().max(1);
    let plateau = AGC_PLATEAU * t_k.len() as f64 / occupied as f64;
    let mut cdf = Vec::with_capacity(bins);
    let mut acc = 0.0;
    for c in &hist {
        acc += c.min(plateau);
        cdf.push(acc);
    }
    let total = acc.max(1.0);
    t_k.iter()
        .map(|&t| (cdf[bin(t)] / total * 255.0).round().clamp(0.0, 255.0) as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_scenes::class::Class;
    use kennel_scenes::material::ids;
    use kennel_scenes::mesh::Surface;

    fn sample(material: u16, normal: Vec3) -> GSample {
        GSample {
            range_m: 5.0,
            dir_world: Vec3::X,
            normal_world: normal,
            surface: Some(Surface {
                class: Class::Building,
                material,
                instance: 0,
            }),
            sun_visible: true,
            lamp_irradiance_rgb: crate::packed_rgb::PackedRgb::ZERO,
            lamp_glint_rgb: crate::packed_rgb::PackedRgb::ZERO,
        }
    }

    #[test]
    fn a_window_seen_from_below_mirrors_the_cold_sky() {
        let table = RadianceTable::default();
        let l = SceneLighting::new(Lighting::Day, 0.0);
        let around = SkyRadiance::new(&table, &l);
        // a vertical pane facing the camera, one point of it looked at 45
        // degrees upwards (from below) and downwards (from above)
        let pane = |dz: f32| GSample {
            dir_world: Vec3::new(1.0, 0.0, dz).normalize(),
            sun_visible: false,
            ..sample(ids::GLASS, -Vec3::X)
        };
        let (from_below, from_above) = (pane(1.0), pane(-1.0));
        // from below it mirrors the sky 45 deg up, colder than the air
        let up = crate::shading::mirror(from_below.dir_world, from_below.normal_world).z as f64;
        assert!((up - 0.5f64.sqrt()).abs() < 1e-6);
        let sky = around.along(up);
        assert!(sky < around.air);
        let hit = Vec3::new(5.0, 0.0, 1.0);
        let origin = |s: &GSample| hit - s.dir_world * s.range_m;
        let radiance = |s: &GSample| at_sensor_radiance(&table, &l, s, origin(s));
        // the same surface temperature, only the mirrored ray differs
        let t = |s: &GSample| surface_temperature_k(&l, s, origin(s));
        assert!((t(&from_below) - t(&from_above)).abs() < 1e-4);
        let m = material(ids::GLASS);
        let want = (1.0 - m.emissivity as f64) * m.specular_fraction as f64 * (around.air - sky);
        let got = radiance(&from_above) - radiance(&from_below);
        assert!((got - want).abs() < 1e-9 * want.abs(), "{got} vs {want}");
        let bt = |s: &GSample| table.brightness_temperature_k(radiance(s));
        assert!(
            bt(&from_below) < bt(&from_above) - 1.0,
            "{} {}",
            bt(&from_below),
            bt(&from_above)
        );
    }

    #[test]
    fn a_low_emissivity_wall_reflects_the_sky_a_wall_sees() {
        // pole metal facing sideways, seen horizontally: its specular part
        // mirrors the surroundings at air temperature, its diffuse part a
        // wall's sky and surroundings, colder than the air
        let table = RadianceTable::default();
        let l = SceneLighting::new(Lighting::Day, 0.0);
        let around = SkyRadiance::new(&table, &l);
        let wall = GSample {
            sun_visible: false,
            ..sample(ids::METAL_POLE, -Vec3::X)
        };
        let m = material(ids::METAL_POLE);
        let t_s = surface_temperature_k(&l, &wall, Vec3::ZERO);
        let (eps, f) = (m.emissivity as f64, m.specular_fraction as f64);
        let wall_sky = around.diffuse_for_plane(0.0);
        assert!(wall_sky < around.air - 3.0, "{wall_sky} vs {}", around.air);
        let want =
            eps * table.radiance(t_s) + (1.0 - eps) * (f * around.air + (1.0 - f) * wall_sky);
        let got = at_sensor_radiance(&table, &l, &wall, Vec3::ZERO);
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
    }

    #[test]
    fn the_fixed_pattern_has_column_stripes_of_their_stated_size() {
        // a uniform wall over the whole 640 x 512 image: neighbouring
        // columns' means differ by the stripes (sigma FPN_COLUMN_K, times
        // sqrt 2 for a difference) and hardly by the vignetting or the
        // per-pixel noise (78 mK / sqrt 512 = 3 mK per column mean)
        let (w, h) = (640usize, 512usize);
        let l = SceneLighting::new(Lighting::Day, 0.0);
        let wall = sample(ids::PLASTER, -Vec3::X);
        let g = crate::gbuffer::GBuffer {
            width: w as u32,
            height: h as u32,
            origin_world_m: Vec3::ZERO,
            samples: vec![wall; w * h],
        };
        let table = RadianceTable::default();
        let none = crate::antialias::EdgeSamples::none();
        let column_means = |sensor_seed: u64, frame_key: u64| -> Vec<f64> {
            let im = thermal_images(&table, &l, &g, &none, sensor_seed, frame_key);
            (0..w)
                .map(|x| {
                    (0..h)
                        .map(|y| im.raw_ck[y * w + x] as f64 * 0.01)
                        .sum::<f64>()
                        / h as f64
                })
                .collect()
        };
        let stripes = |m: &[f64]| -> Vec<f64> { m.windows(2).map(|p| p[1] - p[0]).collect() };
        let sd = |v: &[f64]| {
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
        };
        let (a, b) = (column_means(7, 1), column_means(7, 2));
        // 639 differences: the sigma estimate's own error is about 3 %
        let sigma = sd(&stripes(&a)) / 2f64.sqrt();
        assert!((0.044..0.056).contains(&sigma), "column sigma {sigma} K");
        // fixed: another frame keeps the stripes, another sensor has others
        let (da, db) = (stripes(&a), stripes(&b));
        let dc = stripes(&column_means(8, 1));
        let corr = |x: &[f64], y: &[f64]| {
            let dot: f64 = x.iter().zip(y).map(|(p, q)| p * q).sum();
            dot / (x.iter().map(|p| p * p).sum::<f64>() * y.iter().map(|q| q * q).sum::<f64>())
                .sqrt()
        };
        assert!(corr(&da, &db) > 0.95, "{}", corr(&da, &db));
        assert!(corr(&da, &dc).abs() < 0.15, "{}", corr(&da, &dc));
    }

    #[test]
    fn hotter_and_more_emissive_read_warmer_and_agc_is_monotone() {
        let table = RadianceTable::default();
        let l = SceneLighting::new(Lighting::Day, 0.0);
        let sunlit = sample(ids::ASPHALT, l.sun_direction);
        let shaded = sample(ids::ASPHALT, -l.sun_direction);
        let bt = |s: &GSample| {
            table.brightness_temperature_k(at_sensor_radiance(&table, &l, s, Vec3::ZERO))
        };
        assert!(bt(&sunlit) > bt(&shaded) + 5.0);
        // facing the sun but in a shadow: as cool as the shaded side
        let in_shadow = GSample {
            sun_visible: false,
            ..sunlit
        };
        assert_eq!(
            surface_temperature_k(&l, &in_shadow, Vec3::ZERO),
            surface_temperature_k(&l, &shaded, Vec3::ZERO)
        );
        // same temperature model, low emissivity metal mirrors the cooler surroundings
        let metal = sample(ids::BARE_METAL, l.sun_direction);
        assert!(bt(&metal) < surface_temperature_k(&l, &metal, Vec3::ZERO) - 3.0);
        // painted steel of the same temperature model reads near its surface
        // temperature, warmer than the bare metal
        let painted = sample(ids::METAL_POLE, l.sun_direction);
        assert!(bt(&painted) > bt(&metal) + 5.0);
        assert!(bt(&painted) > surface_temperature_k(&l, &painted, Vec3::ZERO) - 3.0);
        let t = [290.0, 300.0, 295.0, 310.0, 305.0];
        let a = agc(&t);
        for i in 0..5 {
            for j in 0..5 {
                if t[i] < t[j] {
                    assert!(a[i] < a[j]);
                }
            }
        }
        // five single-value bins of the 400 over 290..310 K (0.05 K each),
        // none clipped by the plateau: the CDF in fifths of 255
        assert_eq!(a, [51, 153, 102, 255, 204]);
        assert_eq!(agc(&[300.0; 7]), [128; 7]);
    }
}
