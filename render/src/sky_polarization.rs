//! Polarized skylight: the clear daytime sky by Rayleigh scattering, and
//! that skylight mirrored by a glossy surface (Fresnel reflection of
//! partially polarized light), in the image's angle convention (from +x
//! towards -y, as `crate::polar`).

use crate::polar::{double_angle, Stokes};
use crate::shading::sky_radiance;
use glam::{Affine3A, Vec3};
use kennel_scenes::lighting::SceneLighting;

/// The clear daytime sky's largest degree of linear polarization, 90 deg
/// from the sun: single Rayleigh scattering gives 1, multiple scattering
/// and aerosols bring measured clear skies to about 0.6-0.8 (Coulson,
/// "Polarization and Intensity of Light in the Atmosphere", 1988).
pub const SKY_MAX_DOLP: f32 = 0.7;

/// The degree of linear polarization of clear skylight seen at angle gamma
/// from the sun, from its cosine: the Rayleigh single-scattering form
/// `max sin^2 gamma / (1 + cos^2 gamma)`, `max` = [`SKY_MAX_DOLP`].
#[inline]
pub fn sky_dolp_cos(cos_gamma: f32) -> f32 {
    let c2 = cos_gamma * cos_gamma;
    SKY_MAX_DOLP * (1.0 - c2) / (1.0 + c2)
}

/// Skylight seen looking along the unit `dir_world`: its E-vector sun x
/// ray, normal to the scattering plane and across the ray, unnormalized
/// (length^2 = 1 - cos^2 gamma; the double angles normalize it), and the
/// cosine of its angle gamma from the sun; None at night (skyglow is
/// unpolarized).
#[inline]
pub fn sky_e_vector(l: &SceneLighting, dir_world: Vec3) -> Option<(Vec3, f32)> {
    if l.lighting == kennel_scenes::Lighting::Night {
        return None;
    }
    let cos_gamma = dir_world.dot(l.sun_direction).clamp(-1.0, 1.0);
    Some((l.sun_direction.cross(dir_world), cos_gamma))
}

/// The Stokes vector of skylight along `dir_world` ([`sky_e_vector`],
/// [`sky_dolp_cos`]).
pub fn sky_stokes(l: &SceneLighting, dir_world: Vec3, camera_from_world: &Affine3A) -> Stokes {
    let s0 = sky_radiance(l, dir_world);
    let Some((e, cos_gamma)) = sky_e_vector(l, dir_world) else {
        return Stokes {
            s0,
            s1: Vec3::ZERO,
            s2: Vec3::ZERO,
        };
    };
    // looking at the sun (or away) e is zero and so is the DoLP
    let dolp = sky_dolp_cos(cos_gamma);
    let ec = camera_from_world.transform_vector3(e);
    let (c2, s2) = double_angle(ec.x, -ec.y);
    Stokes {
        s0,
        s1: s0 * (dolp * c2),
        s2: s0 * (dolp * s2),
    }
}

/// The polarization of skylight mirrored towards the camera by a smooth
/// dielectric of refractive index `index` with unit normal `normal_world`,
/// seen along `view_world` (unit, camera to surface): (DoLP, cos 2 phi,
/// sin 2 phi) of the reflected light in the image, phi the angle of the
/// field's major axis projected on the sensor's axes (as [`sky_stokes`]
/// and the diffuse AoLP project theirs).
///
/// The incoming sky's field, split along s (across the plane of incidence)
/// and p, is reflected by the Fresnel amplitudes r_s, r_p (intensities
/// R_s I_s, R_p I_p, coherence r_s r_p U). With the bases p = s x k for the
/// incoming and the reflected wave (k their directions) the usual
/// r_p = (n cos i - cos t) / (n cos i + cos t) applies: at normal incidence
/// the field's line in the world is kept, as a mirror keeps it.
/// Unpolarized skylight gives the specular DoLP (R_s - R_p) / (R_s + R_p)
/// along s, the Brewster angle only s whatever the sky's polarization.
/// Mirrored rays below the horizon see the ground, taken as unpolarized.
#[inline]
pub fn mirrored_sky_polarization(
    l: &SceneLighting,
    normal_world: Vec3,
    view_world: Vec3,
    index: f32,
    camera_from_world: &Affine3A,
) -> (f32, f32, f32) {
    let n = normal_world;
    let mirror = crate::shading::mirror(view_world, n);
    let cos_i = n.dot(-view_world).clamp(0.0, 1.0);
    // r_s = a / b, r_p = c / d; the common factor 1 / (b d)^2 of the three
    // reflected terms cancels in the normalization, so no division here
    let ((a_s, b_s), (c_p, d_p)) = crate::shading::fresnel_amplitudes(cos_i, index);
    let (rs, rp) = (a_s * d_p, c_p * b_s);
    // s across the plane of incidence, unnormalized (any direction across
    // the ray at normal incidence); p_in = s x k_in with k_in = -mirror and
    // p_out = s x k_out with k_out = -view have s's length
    let s_raw = view_world.cross(n);
    let s = if s_raw.length_squared() > 1e-12 {
        s_raw
    } else {
        view_world.any_orthonormal_vector()
    };
    let s2_len = s.length_squared();
    // the incoming sky's Stokes in the (s, p_in) basis: its E-vector
    // sun x mirror, unnormalized, has length^2 1 - cos^2 gamma, which
    // cancels against the DoLP's sin^2 gamma (no root, and no special case
    // looking at the sun); all scaled by w = (1 + cos^2 gamma) |s|^2
    let (mut w, mut q_in, mut u_in) = (1.0, 0.0, 0.0);
    if let Some((e, cos_g)) = sky_e_vector(l, mirror).filter(|_| mirror.z >= 0.0) {
        let p_in = s.cross(-mirror);
        let (a, b) = (e.dot(s), e.dot(p_in));
        w = (1.0 + cos_g * cos_g) * s2_len;
        q_in = SKY_MAX_DOLP * (a * a - b * b);
        u_in = SKY_MAX_DOLP * 2.0 * a * b;
    }
    let (i_s, i_p) = (rs * rs * (w + q_in), rp * rp * (w - q_in));
    let s0 = i_s + i_p;
    // (s, p_out) Stokes; 2 u_in: the halves of I_s and I_p are doubled
    let (q, u) = (i_s - i_p, 2.0 * rs * rp * u_in);
    // |(q, u)| by a square root: libm's hypotf (overflow-safe, in double
    // precision) was 1 % of a frame's cycles; q and u stay below ~1e3 here
    let r = (q * q + u * u).sqrt();
    if s0 <= 0.0 || r <= 1e-12 * s0 {
        return (0.0, 1.0, 0.0);
    }
    // the major axis d = cos chi s + sin chi p_out, 2 chi = atan2(u, q),
    // projected on the sensor's axes (x, y' = -y): its double angle from
    // the projections of s and p_out, with cos^2 chi = (r + q) / 2r,
    // sin^2 chi = (r - q) / 2r, 2 sin chi cos chi = u / r (the 1 / r
    // cancels in the double angle): no half angle, no root
    let p_out = s.cross(-view_world);
    let (sc, pc) = (
        camera_from_world.transform_vector3(s),
        camera_from_world.transform_vector3(p_out),
    );
    let (sx, sy, px, py) = (sc.x, -sc.y, pc.x, -pc.y);
    let (cc, ss, sc2) = ((r + q) * 0.5, (r - q) * 0.5, u * 0.5);
    // |d|^2 (dx^2 - dy^2) and |d|^2 2 dx dy, up to the common 1 / r
    let xx = cc * sx * sx + ss * px * px + 2.0 * sc2 * sx * px;
    let yy = cc * sy * sy + ss * py * py + 2.0 * sc2 * sy * py;
    let xy = cc * sx * sy + ss * px * py + sc2 * (sx * py + px * sy);
    let norm = xx + yy;
    if norm <= 0.0 {
        return (r / s0, 1.0, 0.0);
    }
    let inv = 1.0 / norm;
    (r / s0, (xx - yy) * inv, 2.0 * xy * inv)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::polar::specular_dolp_cos;

    /// The camera at the origin looking along world +x with OpenCV axes:
    /// c_x = -w_y, c_y = -w_z, c_z = w_x.
    pub(crate) fn camera_along_x() -> Affine3A {
        Affine3A::from_mat3(glam::Mat3::from_cols(
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
        ))
    }

    /// AoLP in degrees of a Stokes vector's first channel.
    pub(crate) fn aolp_deg(st: &Stokes) -> f32 {
        (st.s2.x.atan2(st.s1.x) / 2.0).to_degrees()
    }

    /// `a - b` folded into -90 .. 90 deg (AoLP is modulo 180).
    pub(crate) fn angle_diff(a: f32, b: f32) -> f32 {
        ((a - b).rem_euclid(180.0) + 90.0).rem_euclid(180.0) - 90.0
    }

    #[test]
    fn skylight_is_polarized_across_the_scattering_plane() {
        let mut l = SceneLighting::new(kennel_scenes::Lighting::Day, 0.0);
        let cam = camera_along_x();
        let dolp = |st: &Stokes| st.s1.x.hypot(st.s2.x) / st.s0.x;
        let sky = |l: &SceneLighting, d: Vec3| sky_stokes(l, d.normalize(), &cam);
        // the sun at the zenith, looking at the horizon: 90 deg from the
        // sun, the largest DoLP, the E-vector horizontal (AoLP 0)
        l.sun_direction = Vec3::Z;
        let st = sky(&l, Vec3::X);
        assert!((dolp(&st) - SKY_MAX_DOLP).abs() < 1e-5);
        assert!(angle_diff(aolp_deg(&st), 0.0).abs() < 0.01);
        // the sun low on the left: the E-vector vertical ahead (AoLP 90)
        l.sun_direction = Vec3::Y;
        let st = sky(&l, Vec3::X);
        assert!((dolp(&st) - SKY_MAX_DOLP).abs() < 1e-5);
        assert!(angle_diff(aolp_deg(&st), 90.0).abs() < 0.01);
        // 60 deg from the sun: 0.7 x 0.75 / 1.25 = 0.42; towards and away
        // from the sun unpolarized
        let st = sky(&l, Vec3::new(3f32.sqrt(), 1.0, 0.0));
        assert!((dolp(&st) - 0.42).abs() < 1e-4, "{}", dolp(&st));
        l.sun_direction = Vec3::NEG_X;
        assert!(dolp(&sky(&l, Vec3::X)) < 1e-6);
        // the S0 is the sky's radiance, and the night sky is unpolarized
        assert_eq!(
            st.s0,
            sky_radiance(&l, Vec3::new(3f32.sqrt(), 1.0, 0.0).normalize())
        );
        let night = SceneLighting::new(kennel_scenes::Lighting::Night, 0.0);
        let st = sky(&night, Vec3::new(1.0, 0.0, 0.5));
        assert_eq!((st.s1, st.s2), (Vec3::ZERO, Vec3::ZERO));
    }

    /// (DoLP, AoLP deg) of skylight mirrored by glass (n 1.52) of normal
    /// `n`, seen along `v` by the camera looking along +x.
    fn mirrored(l: &SceneLighting, n: Vec3, v: Vec3) -> (f32, f32) {
        let (dolp, c2, s2) = mirrored_sky_polarization(l, n, v, 1.52, &camera_along_x());
        (dolp, (s2.atan2(c2) / 2.0).to_degrees())
    }

    #[test]
    fn unpolarized_skylight_mirrors_with_the_specular_dolp_across_the_plane() {
        // the night sky, a pane seen 50 deg off its normal in the horizontal
        // plane: the specular DoLP of RIG.md's formula, the E-vector along s,
        // vertical in the image (AoLP 90)
        let night = SceneLighting::new(kennel_scenes::Lighting::Night, 0.0);
        let t = 50f32.to_radians();
        let n = Vec3::new(-t.cos(), t.sin(), 0.0);
        let (dolp, aolp) = mirrored(&night, n, Vec3::X);
        let want = specular_dolp_cos(1.52, t.cos() as f64) as f32;
        assert!((dolp - want).abs() < 1e-5, "{dolp} vs {want}");
        assert!(angle_diff(aolp, 90.0).abs() < 0.01, "{aolp}");
    }

    #[test]
    fn mirrored_rays_below_the_horizon_see_an_unpolarized_ground() {
        // a vertical pane looked at from above mirrors the ground: by day
        // as at night, while from below it mirrors the polarized sky
        let day = SceneLighting::new(kennel_scenes::Lighting::Day, 0.0);
        let night = SceneLighting::new(kennel_scenes::Lighting::Night, 0.0);
        let n = Vec3::new(-1.0, 0.3, 0.0).normalize();
        let down = Vec3::new(1.0, 0.0, -0.5).normalize();
        assert_eq!(mirrored(&day, n, down), mirrored(&night, n, down));
        let up = Vec3::new(1.0, 0.0, 0.5).normalize();
        assert_ne!(mirrored(&day, n, up), mirrored(&night, n, up));
    }

    #[test]
    fn at_brewsters_angle_only_s_is_reflected_whatever_the_sky() {
        // by day, the sky's E-vector at some angle to the plane of incidence
        let mut l = SceneLighting::new(kennel_scenes::Lighting::Day, 0.0);
        l.sun_direction = Vec3::new(0.3, -0.5, 0.8).normalize();
        let t = 1.52f32.atan();
        let n = Vec3::new(-t.cos(), t.sin(), 0.0);
        let (dolp, aolp) = mirrored(&l, n, Vec3::X);
        assert!((dolp - 1.0).abs() < 1e-4, "{dolp}");
        assert!(angle_diff(aolp, 90.0).abs() < 0.01, "{aolp}");
    }

    #[test]
    fn near_normal_incidence_keeps_the_skys_line_and_dolp() {
        // a pane 2 deg off facing the camera mirrors the sky behind it, whose
        // E-vector (sun x mirror, the sun 90 deg away) lies at 45 deg to the
        // plane of incidence: world line (0, 1, 1), in the image (-1, 1) / 2^0.5,
        // AoLP 135 deg (a wrong sign of r_s r_p would give 45)
        let mut l = SceneLighting::new(kennel_scenes::Lighting::Day, 0.0);
        l.sun_direction = Vec3::new(0.0, -1.0, 1.0).normalize();
        let t = 2f32.to_radians();
        let n = Vec3::new(-t.cos(), t.sin(), 0.0);
        let (dolp, aolp) = mirrored(&l, n, Vec3::X);
        let m = crate::shading::mirror(Vec3::X, n);
        let sky_dolp = sky_dolp_cos(sky_e_vector(&l, m).unwrap().1);
        // the mirror ray is 4 deg off the plane normal to the sun
        assert!(sky_dolp > 0.69, "{sky_dolp}");
        assert!(
            (dolp - sky_dolp).abs() < 0.01 * sky_dolp,
            "{dolp} vs {sky_dolp}"
        );
        assert!(angle_diff(aolp, 135.0).abs() < 1.0, "{aolp}");
    }
}
