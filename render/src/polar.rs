//! The polarization camera: a Stokes vector per pixel from the Fresnel model,
//! then the four polarizer angles, each as a BayerRG mosaic
//! (PolarizedAngles_0d_45d_90d_135d_BayerRG8).
//!
//! Angles are measured in the image from the +x (right) axis towards -y (up).

use crate::antialias::SubpixelLayout;
use crate::gbuffer::GSample;
use crate::shading::round_to_u8;
use crate::shading::surface_radiance;
use crate::sky_polarization::{mirrored_sky_polarization, sky_stokes};
use glam::{Affine3A, Vec3};
use kennel_scenes::lighting::SceneLighting;
use kennel_scenes::material::material;
use kennel_scenes::rng::hash_normal4_fast;
use rayon::prelude::*;

/// RIG.md: degree of linear polarization of specular reflection.
pub fn specular_dolp(n: f64, theta: f64) -> f64 {
    specular_dolp_cos(n, theta.cos())
}

/// [`specular_dolp`] from the cosine of the incidence angle (no trigonometry).
pub fn specular_dolp_cos(n: f64, c: f64) -> f64 {
    let s2 = 1.0 - c * c;
    let root = (n * n - s2).sqrt();
    2.0 * s2 * c * root / (n * n - s2 - n * n * s2 + 2.0 * s2 * s2)
}

/// RIG.md: degree of linear polarization of diffuse reflection.
pub fn diffuse_dolp(n: f64, theta: f64) -> f64 {
    diffuse_dolp_cos(n, theta.cos())
}

/// [`diffuse_dolp`] from the cosine of the emergence angle (no trigonometry).
pub fn diffuse_dolp_cos(n: f64, c: f64) -> f64 {
    let s2 = 1.0 - c * c;
    let root = (n * n - s2).sqrt();
    (n - 1.0 / n).powi(2) * s2 / (2.0 + 2.0 * n * n - (n + 1.0 / n).powi(2) * s2 + 4.0 * c * root)
}

/// (cos 2 phi, sin 2 phi) of the angle phi of the image vector (x, y), by
/// the double-angle identities ((1, 0) for the zero vector, as atan2(0, 0) = 0).
#[inline]
pub(crate) fn double_angle(x: f32, y: f32) -> (f32, f32) {
    let r2 = x * x + y * y;
    if r2 <= 0.0 {
        return (1.0, 0.0);
    }
    ((x * x - y * y) / r2, 2.0 * x * y / r2)
}

/// Linear Stokes vector (S0, S1, S2) per colour channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stokes {
    pub s0: Vec3,
    pub s1: Vec3,
    pub s2: Vec3,
}

impl Stokes {
    /// Intensity behind a polarizer at `angle_rad`: (S0 + S1 cos 2a + S2 sin 2a) / 2.
    pub fn intensity(&self, angle_rad: f32) -> Vec3 {
        (self.s0 + self.s1 * (2.0 * angle_rad).cos() + self.s2 * (2.0 * angle_rad).sin()) * 0.5
    }
}

/// The Stokes vector of a sample; `camera_from_world` gives the image axes.
pub fn stokes(
    l: &SceneLighting,
    s: &GSample,
    origin: Vec3,
    camera_from_world: &Affine3A,
) -> Stokes {
    let Some(surf) = s.surface else {
        return sky_stokes(l, s.dir_world, camera_from_world);
    };
    let m = material(surf.material);
    let r = surface_radiance(l, s, origin);
    let (diffuse, glints) = (r.diffuse, r.specular_glints);
    // the cosine of the angle between normal and view, without acos / sin / cos
    let cos_theta = s.normal_world.dot(-s.dir_world).clamp(-1.0, 1.0) as f64;
    let n = m.refractive_index as f64;
    let (rho_d, rho_s) = (
        diffuse_dolp_cos(n, cos_theta) as f32,
        specular_dolp_cos(n, cos_theta).clamp(0.0, 1.0) as f32,
    );
    // AoLP: diffuse in the plane of emergence (the normal and the view ray),
    // along e = n - (n.v) v, the normal's part across the ray, whose
    // components on the sensor's axes the polarizers take (from +x towards
    // -y); specular + 90 deg. Off the optical axis e is not the normal's
    // own image direction: on the ground at the image's sides they differ
    // by up to 7 deg.
    let nc = camera_from_world.transform_vector3(s.normal_world);
    let vc = camera_from_world.transform_vector3(s.dir_world);
    let e = nc - nc.dot(vc) * vc;
    let (c2, s2) = double_angle(e.x, -e.y);
    // s, across the plane of incidence, projected on the sensor's axes: the
    // specular parts' reference (90 deg from e on the optical axis)
    let sc = vc.cross(nc);
    let (c2s, s2s) = double_angle(sc.x, -sc.y);
    // the sun's and lamps' highlights (unpolarized sources) along s
    let spec = glints * rho_s;
    // the mirrored sky, polarized itself by day, through the Fresnel
    // reflection
    let (dolp_sky, c2_sky, s2_sky) = mirrored_sky_polarization(
        l,
        s.normal_world,
        s.dir_world,
        m.refractive_index,
        camera_from_world,
    );
    let sky = r.specular_sky * dolp_sky;
    let diff = diffuse * rho_d;
    Stokes {
        s0: r.total(),
        s1: diff * c2 + spec * c2s + sky * c2_sky,
        s2: diff * s2 + spec * s2s + sky * s2_sky,
    }
}

/// Polarizer angles of the output channels, in channel order (RIG.md).
pub const CHANNEL_ANGLES_DEG: [f32; 4] = [0.0, 45.0, 90.0, 135.0];

/// (cos 2a, sin 2a) of the channel angles 0, 45, 90, 135 deg (exact).
const CHANNEL_COS_SIN_2A: [(f32, f32); 4] = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)];

/// The BayerRG colour of pixel (x, y): 0 red, 1 green, 2 blue.
pub fn bayer_rg_channel(x: u32, y: u32) -> usize {
    match (y % 2, x % 2) {
        (0, 0) => 0,
        (1, 1) => 2,
        _ => 1,
    }
}

/// Linear gain from radiance to the 8-bit code (polarization raw data is
/// linear). By day the brightest clear sky, blue at the zenith (radiance
/// 0.95) at the sky's largest DoLP (0.7), sends 0.5 x 0.95 x 1.7 = 0.81 through
/// its best polarizer: 227 codes at 1.1, 3.7 noise sigmas below full scale,
/// so the sky's four angles keep its polarization. (At 1.6, on the campus
/// by day, 99 % of the sky's blue pixels and 25 % of all its pixels had an
/// angle at 255, now none; the sky's DoLP read 0.42 in blue against 0.52 in
/// red and green.)
pub fn polar_gain(l: &SceneLighting) -> f32 {
    match l.lighting {
        kennel_scenes::Lighting::Day => 1.1,
        kennel_scenes::Lighting::Night => 4.5,
    }
}

/// The RGBA8 buffer: per pixel the four angles' intensity of its Bayer
/// colour. With `aa` taken at the four micro-pixels
/// ([`SubpixelLayout::PolarizerQuadrants`], as the rig's camera does) each
/// angle takes its own micro-pixel's Stokes vector; with samples spread over
/// the pixel, every angle takes their mean.
pub fn polar_mosaic(
    l: &SceneLighting,
    samples: &[GSample],
    aa: &crate::antialias::EdgeSamples,
    origin: Vec3,
    camera_from_world: &Affine3A,
    width: u32,
    frame_key: u64,
) -> Vec<u8> {
    let gain = polar_gain(l);
    let w = width as usize;
    // row by row, so that no pixel needs a division for its column and row
    let mut out = vec![0u8; samples.len() * 4];
    out.par_chunks_mut(w * 4).enumerate().for_each(|(y, row)| {
        for (x, px) in row.chunks_exact_mut(4).enumerate() {
            let i = y * w + x;
            let ch = bayer_rg_channel(x as u32, y as u32);
            // per angle the Stokes vector of what its micro-pixel sees
            let at = |x: &GSample| {
                let st = stokes(l, x, origin, camera_from_world);
                Vec3::new(st.s0[ch], st.s1[ch], st.s2[ch])
            };
            let per_angle: [Vec3; 4] = match (aa.of_pixel(i), aa.layout()) {
                (Some(sub), SubpixelLayout::PolarizerQuadrants) => {
                    std::array::from_fn(|k| at(&sub[k]))
                }
                // the centre alone, or samples spread over the whole pixel:
                // one (mean) Stokes vector for every angle
                _ => [aa.mean(i, &samples[i], at); 4],
            };
            let noise = hash_normal4_fast(pixel_noise_key(frame_key, i));
            for k in 0..4 {
                let [s0, s1, s2] = per_angle[k].to_array();
                let (c2, s2a) = CHANNEL_COS_SIN_2A[k];
                // I_a = (S0 + S1 cos 2a + S2 sin 2a) / 2 for this pixel's Bayer colour
                let v = 0.5 * (s0 + s1 * c2 + s2 * s2a) * gain * 255.0;
                let sigma = (1.0 + 0.25 * if v > 0.0 { v } else { 0.0 }).sqrt();
                px[k] = round_to_u8(v + sigma * noise[k]);
            }
        }
    });
    out
}

/// The noise key of pixel `pixel` (row-major, of one angle's image) under
/// the camera's key.
#[inline]
pub(crate) fn pixel_noise_key(camera_key: u64, pixel: usize) -> u64 {
    camera_key ^ (pixel as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sky_polarization::tests::{angle_diff, aolp_deg, camera_along_x};

    #[test]
    fn brewster_angle_gives_full_specular_polarization() {
        let n = 1.5f64;
        let brewster = n.atan();
        assert!((brewster.to_degrees() - 56.31).abs() < 0.01);
        assert!((specular_dolp(n, brewster) - 1.0).abs() < 1e-9);
        assert!(specular_dolp(n, 0.3) < 0.5);
        // values computed apart (Python, the Fresnel amplitudes below)
        assert!((diffuse_dolp(n, 60f64.to_radians()) - 0.095_941_48).abs() < 1e-7);
        assert!((diffuse_dolp(n, 90f64.to_radians()) - 0.384_615_38).abs() < 1e-7);
        assert!((specular_dolp(n, 45f64.to_radians()) - 0.831_479_42).abs() < 1e-7);
        assert!(diffuse_dolp(n, 0.0).abs() < 1e-12);
        assert!(diffuse_dolp(n, 1.4) > diffuse_dolp(n, 0.7));
    }

    #[test]
    fn the_dolp_forms_follow_from_fresnels_reflectances() {
        // Fresnel's power reflectances at incidence t on a dielectric of index
        // n: reflection polarizes by (Rs - Rp) / (Rs + Rp); light leaving the
        // surface (diffuse), transmitted with 1 - R by reciprocity, by
        // (Tp - Ts) / (Tp + Ts) = (Rs - Rp) / (2 - Rs - Rp)
        for n in [1.33, 1.5, 1.6] {
            for k in 1..=85 {
                let t = (k as f64).to_radians();
                let (c, ct) = (t.cos(), (1.0 - (t.sin() / n).powi(2)).sqrt());
                let rs = ((c - n * ct) / (c + n * ct)).powi(2);
                let rp = ((n * c - ct) / (n * c + ct)).powi(2);
                let specular = (rs - rp) / (rs + rp);
                let diffuse = (rs - rp) / (2.0 - rs - rp);
                assert!((specular_dolp(n, t) - specular).abs() < 1e-9, "{n} {k}");
                assert!((diffuse_dolp(n, t) - diffuse).abs() < 1e-9, "{n} {k}");
            }
        }
    }

    #[test]
    fn the_trigonometry_free_forms_equal_the_angle_forms() {
        for k in 0..=89 {
            let t = (k as f64).to_radians();
            for n in [1.33, 1.5, 1.6] {
                assert!(
                    (specular_dolp_cos(n, t.cos()) - {
                        let (s, c) = (t.sin(), t.cos());
                        2.0 * s * s * c * (n * n - s * s).sqrt()
                            / (n * n - s * s - n * n * s * s + 2.0 * s.powi(4))
                    })
                    .abs()
                        < 1e-12
                );
                let diffuse = {
                    let (s2, c) = (t.sin().powi(2), t.cos());
                    (n - 1.0 / n).powi(2) * s2
                        / (2.0 + 2.0 * n * n - (n + 1.0 / n).powi(2) * s2
                            + 4.0 * c * (n * n - s2).sqrt())
                };
                assert!((diffuse_dolp_cos(n, t.cos()) - diffuse).abs() < 1e-12);
            }
        }
        for k in 0..72 {
            let phi = (k as f32 * 5.0 + 1.0).to_radians();
            let (x, y) = (0.7 * phi.cos(), 0.7 * phi.sin());
            let (c2, s2) = double_angle(x, y);
            assert!((c2 - (2.0 * phi).cos()).abs() < 1e-6, "{k}");
            assert!((s2 - (2.0 * phi).sin()).abs() < 1e-6, "{k}");
        }
        assert_eq!(double_angle(0.0, 0.0), (1.0, 0.0));
    }

    #[test]
    fn stokes_round_trip_through_four_angles() {
        let st = Stokes {
            s0: Vec3::splat(0.8),
            s1: Vec3::splat(0.12),
            s2: Vec3::splat(-0.2),
        };
        let i: Vec<Vec3> = CHANNEL_ANGLES_DEG
            .iter()
            .map(|a| st.intensity(a.to_radians()))
            .collect();
        let s0 = (i[0] + i[1] + i[2] + i[3]) * 0.5;
        let s1 = i[0] - i[2];
        let s2 = i[1] - i[3];
        assert!(
            (s0 - st.s0).length() < 1e-6
                && (s1 - st.s1).length() < 1e-6
                && (s2 - st.s2).length() < 1e-6
        );
        let dolp = (s1.x * s1.x + s2.x * s2.x).sqrt() / s0.x;
        let aolp = s2.x.atan2(s1.x) / 2.0;
        let forward = st.intensity(0.3);
        assert!((forward.x - s0.x / 2.0 * (1.0 + dolp * (2.0 * (0.3 - aolp)).cos())).abs() < 1e-6);
    }

    #[test]
    fn a_rendered_matte_sample_has_the_diffuse_dolp_of_its_view_angle() {
        use kennel_scenes::class::Class;
        use kennel_scenes::material::{ids, material};
        use kennel_scenes::mesh::Surface;
        // soil lit by a lamp at night: the diffuse part is all but the whole
        // of the light (its 2 % specular mirrors the dark night sky), so the
        // rendered DoLP is RIG.md's diffuse formula at the angle between the
        // normal and the view ray, not the light's
        let l = SceneLighting::new(kennel_scenes::Lighting::Night, 0.0);
        let n_soil = f64::from(material(ids::SOIL).refractive_index);
        for view_deg in [30.0f32, 60.0, 80.0] {
            let t = view_deg.to_radians();
            let s = GSample {
                range_m: 3.0,
                // looking down at the ground, view_deg from its normal
                dir_world: Vec3::new(t.sin(), 0.0, -t.cos()),
                normal_world: Vec3::Z,
                surface: Some(Surface {
                    class: Class::Terrain,
                    material: ids::SOIL,
                    instance: 0,
                }),
                sun_visible: false,
                lamp_irradiance_rgb: crate::packed_rgb::PackedRgb::pack(Vec3::splat(5.0)),
                lamp_glint_rgb: crate::packed_rgb::PackedRgb::ZERO,
            };
            let st = stokes(&l, &s, Vec3::ZERO, &camera_along_x());
            for c in 0..3 {
                let dolp = f64::from((st.s1[c].powi(2) + st.s2[c].powi(2)).sqrt() / st.s0[c]);
                let want = diffuse_dolp(n_soil, f64::from(t));
                // within 0.1 %: the unpolarized share of the night sky's mirror
                // and float rounding (0.02 % at 30 deg), where the DoLP at 60
                // and 80 deg is 5.7x and 14.5x the one at 30
                assert!(
                    (dolp - want).abs() < 1e-3 * want,
                    "{view_deg} deg: {dolp} vs {want}"
                );
            }
        }
    }

    #[test]
    fn off_axis_aolp_lies_in_the_plane_of_emergence() {
        use kennel_scenes::class::Class;
        use kennel_scenes::material::ids;
        use kennel_scenes::mesh::Surface;
        let mut l = SceneLighting::new(kennel_scenes::Lighting::Day, 0.0);
        // the sun behind and above the camera: diffuse polarization dominates
        l.sun_direction = Vec3::new(-1.0, 0.0, 1.0).normalize();
        // the ground seen right of and below the optical axis: in camera
        // axes v = (0.5, 0.3, 1) / |.|, the ground's normal (0, -1, 0), so
        // e = n - (n.v) v and AoLP = atan2(1 - v_y^2, v_x v_y) = 83.16 deg;
        // the normal's own image direction would give 90
        let v = Vec3::new(0.5, 0.3, 1.0).normalize();
        let want = (1.0 - v.y * v.y).atan2(v.x * v.y).to_degrees();
        assert!((want - 83.16).abs() < 0.01, "{want}");
        let s = GSample {
            range_m: 3.0,
            dir_world: Vec3::new(v.z, -v.x, -v.y),
            normal_world: Vec3::Z,
            surface: Some(Surface {
                class: Class::Sidewalk,
                material: ids::CONCRETE,
                instance: 0,
            }),
            sun_visible: true,
            lamp_irradiance_rgb: crate::packed_rgb::PackedRgb::ZERO,
            lamp_glint_rgb: crate::packed_rgb::PackedRgb::ZERO,
        };
        let st = stokes(&l, &s, Vec3::ZERO, &camera_along_x());
        let got = aolp_deg(&st);
        // within 0.3 deg: the concrete's weak mirror of the polarized day
        // sky turns it by about 0.12 deg
        assert!(angle_diff(got, want).abs() < 0.3, "{got} vs {want}");
        // mirrored to the left of the axis, the angle mirrors about 90
        let left = GSample {
            dir_world: Vec3::new(v.z, v.x, -v.y),
            ..s
        };
        let got = aolp_deg(&stokes(&l, &left, Vec3::ZERO, &camera_along_x()));
        assert!(angle_diff(got, 180.0 - want).abs() < 0.3, "{got}");
    }

    #[test]
    fn aolp_follows_the_normal_azimuth() {
        use kennel_scenes::class::Class;
        use kennel_scenes::material::ids;
        use kennel_scenes::mesh::Surface;
        let mut l = SceneLighting::new(kennel_scenes::Lighting::Day, 0.0);
        // the sun behind the camera lights the surface: diffuse polarization dominates concrete
        l.sun_direction = Vec3::NEG_X;
        // camera at the origin looking along world +x with OpenCV axes: c_x = -w_y, c_y = -w_z, c_z = w_x
        let cam_from_world = Affine3A::from_mat3(glam::Mat3::from_cols(
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
        ));
        for az_deg in [0.0f32, 30.0, 60.0, 120.0] {
            let az = az_deg.to_radians();
            // normal tilted 60 deg from the view axis towards image direction az (x right, up)
            let img = Vec3::new(az.cos(), az.sin(), 0.0); // (right, up) in image terms
            let n_world =
                (Vec3::NEG_X * 0.5 + (Vec3::NEG_Y * img.x + Vec3::Z * img.y) * 0.866).normalize();
            let s = GSample {
                range_m: 3.0,
                dir_world: Vec3::X,
                normal_world: n_world,
                surface: Some(Surface {
                    class: Class::Building,
                    material: ids::CONCRETE,
                    instance: 0,
                }),
                sun_visible: true,
                lamp_irradiance_rgb: crate::packed_rgb::PackedRgb::ZERO,
                lamp_glint_rgb: crate::packed_rgb::PackedRgb::ZERO,
            };
            let st = stokes(&l, &s, Vec3::ZERO, &cam_from_world);
            let aolp = (st.s2.x.atan2(st.s1.x) / 2.0).to_degrees();
            let diff = ((aolp - az_deg).rem_euclid(180.0) + 90.0).rem_euclid(180.0) - 90.0;
            assert!(diff.abs() < 0.5, "az {az_deg}: aolp {aolp}");
            // glass is dominated by the specular sky reflection: AoLP turns
            // by 90 deg (the night sky, unpolarized: by day the sky's own
            // polarization is reflected too)
            let night = SceneLighting::new(kennel_scenes::Lighting::Night, 0.0);
            let g = GSample {
                surface: Some(Surface {
                    class: Class::Building,
                    material: ids::GLASS,
                    instance: 0,
                }),
                ..s
            };
            let st = stokes(&night, &g, Vec3::ZERO, &cam_from_world);
            let aolp = (st.s2.x.atan2(st.s1.x) / 2.0).to_degrees();
            let diff = ((aolp - az_deg - 90.0).rem_euclid(180.0) + 90.0).rem_euclid(180.0) - 90.0;
            assert!(diff.abs() < 0.5, "glass az {az_deg}: aolp {aolp}");
        }
    }
}
