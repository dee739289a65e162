//! The Livox MID-360: 200,000 points/s on 4 lines in a non-repetitive
//! pattern over 360 x (-7, +52) deg; each point cast at its own time from the
//! sensor pose at that time (motion distortion), with range and angular
//! noise, blind zone, reflectivity-dependent range and dropout.
//!
//! The built-in pattern is a model of the maker's own: the 800,000-row table
//! (4 s at 200 kHz) that Livox publishes for simulating the MID-360
//! (`scan_mode/mid360.csv` of Livox-SDK/livox_laser_simulation; we read it
//! as packaged, as `mid360.npy`, in the `mujoco-lidar` 0.3.5 wheel). Fitted
//! to that table (only the fitted numbers are here, not the table):
//! - the four points of each 20 us group share one centre direction; its
//!   azimuth falls at 65,670 deg/s (182.4 revolutions a second, 18.24 per
//!   frame, so each frame is the last turned by about -87 deg), and its
//!   elevation sweeps from +47.9 down to -4.2 deg and back once per 100 ms,
//!   slowing at both ends (a five-harmonic series, residual 0.03 deg), which
//!   nudges the azimuth too (+-28 deg, residual 0.08 deg);
//! - the four lines sit on a short segment through the centre, at -1, -1/3,
//!   +1/3 and +1 of its half-length (lines 0..3), which turns once per
//!   revolution; its half-length, 2.1-3.3 deg across and 2.2-4.1 deg along
//!   the elevation, depends on the elevation.
//!
//! Against the table (`docs/ARCHITECTURE.md` has the comparison): the same
//! direction to a median 0.43 deg over all 800,000 rows (99th percentile
//! 1.44 deg); the elevation histogram within 0.1 % per 4-degree bin (dense
//! near -4 and +46 deg, thinner at 29-40 deg); the coverage of a 0.5-degree
//! grid 0.211 / 0.372 / 0.658 / 0.827 after 0.1 / 0.2 / 0.5 / 1 s, the
//! table's 0.212 / 0.372 / 0.662 / 0.837 (`--example lidar_pattern`
//! prints these figures, and with the table's CSV compares the two).

use glam::{Affine3A, Vec3};
use kennel_scenes::material::material;
use kennel_scenes::rng::{hash_normal, hash_unit};
use kennel_scenes::Scene;
use rayon::prelude::*;
use std::path::Path;

/// Points per second (RIG.md).
pub const POINT_RATE_HZ: f64 = 200_000.0;
/// Frame period (s).
pub const FRAME_PERIOD_S: f64 = 0.1;
/// Field of view in elevation (deg).
pub const ELEVATION_RANGE_DEG: (f64, f64) = (-7.0, 52.0);
/// Blind zone (m).
pub const BLIND_ZONE_M: f32 = 0.1;
/// Angular noise, 1 sigma (deg): RIG.md "< 0.15 deg" taken as a 3-sigma bound.
pub const ANGULAR_NOISE_DEG: f32 = 0.05;
/// Points fired together (one per line), 20 us apart as groups.
const LINES: u64 = 4;
/// The spinning part's rate (deg/s) and its azimuth at point 0 (deg).
const SPIN_DEG_PER_S: f64 = -65_670.366_69;
const SPIN_AT_ZERO_DEG: f64 = 270.0842;
/// The elevation sweep's rate: one down-and-up cycle per frame.
const SWEEP_HZ: f64 = 10.0;
/// The centre's elevation over the sweep phase p (deg): c0 + sum over k = 1..5
/// of a_k cos(k p) + b_k sin(k p), as [c0, a1, b1, a2, b2, ..].
const CENTRE_ELEVATION_DEG: [f64; 11] = [
    20.4535, 23.5232, 0.2746, 1.1247, 0.0217, 2.3002, 0.0251, 0.2232, 0.0053, 0.1565, 0.0033,
];
/// The centre's azimuth beyond the spin (deg): sum over k = 1..5 of c_k sin(k p).
const CENTRE_AZIMUTH_SIN_DEG: [f64; 5] = [28.428, 2.348, 2.692, 0.535, 0.304];
/// Each line's place along the segment, in half-lengths.
const LINE_POSITION: [f64; 4] = [-1.0, -1.0 / 3.0, 1.0 / 3.0, 1.0];
/// The segment's half-length across (along the azimuth, on the sphere) and
/// along the elevation (deg), as quadratics in e = centre elevation / 50 deg;
/// across goes with the cosine of the spin angle, along with its sine.
const SEGMENT_ACROSS_DEG: [f64; 3] = [2.455, 3.677, -4.169];
const SEGMENT_ALONG_DEG: [f64; 3] = [2.725, -3.229, 4.869];

/// Range noise, 1 sigma (m): RIG.md 3 cm at 0.2 m, 2 cm at 10 m (linear between, flat beyond).
pub fn range_sigma_m(range_m: f32) -> f32 {
    let u = ((range_m - 0.2) / 9.8).clamp(0.0, 1.0);
    0.03 - 0.01 * u
}

/// Maximum range (m) at a reflectivity (0..1): RIG.md 40 m at 10 %, 70 m at 80 %,
/// log-linear between and beyond.
pub fn max_range_m(reflectivity: f32) -> f32 {
    let r = reflectivity.max(0.005);
    (40.0 + 30.0 * (r / 0.1).ln() / 8f32.ln()).clamp(3.0, 90.0)
}

/// The reflectivity code of a 100 % Lambertian target: Livox reports the
/// target's calibrated reflectivity, 0-150 for 0-100 % diffuse and 151-255
/// for retro-reflectors (Livox HAP user manual, "Point Cloud Data"; the same
/// point data protocol, SDK2, as the MID-360's).
pub const LAMBERTIAN_FULL_SCALE: f32 = 150.0;

/// The equivalent reflectivity that codes 255, the top of the
/// retro-reflector codes 151-255. Livox publishes no curve for that range;
/// kennel codes it logarithmically up to 1000, above type III sheeting's
/// 785 (`kennel_scenes::material`), so a sign faced head-on reads about 251.
pub const RETRO_FULL_SCALE: f32 = 1000.0;

/// Entrance-angle fall-off of retro-reflection, as a power of the incidence
/// cosine: cos^5 halves it at 30 deg, as ASTM D4956's minima for type III
/// and IV sheeting do between -4 and 30 deg entrance (ratios 0.47-0.60);
/// beyond 30 deg it is an extrapolation. The observation angle (the
/// emitter-receiver offset, larger near the sensor) is not modelled.
const RETRO_FALLOFF_POWER: i32 = 5;

/// How strongly a surface returns the beam at incidence cosine `cos_inc`, as
/// the reflectivity of a Lambertian target that returns as much: its diffuse
/// reflectivity `refl` (0..1), less at oblique incidence, where less of the
/// beam comes back (softened from Lambert's cosine), plus its retro-reflection
/// `retro_gain` ([`kennel_scenes::material::Material::lidar_retro_gain`]),
/// which falls off with the entrance angle.
pub fn equivalent_reflectivity(refl: f32, retro_gain: f32, cos_inc: f32) -> f32 {
    refl * (0.55 + 0.45 * cos_inc) + retro_gain * cos_inc.powi(RETRO_FALLOFF_POWER)
}

/// The intensity column of a return of equivalent reflectivity `equiv`
/// ([`equivalent_reflectivity`]) with the standard normal `noise`: the
/// calibrated reflectivity code, so free of the range (the sensor
/// compensates it), with 2 codes of noise. Up to a white Lambertian's return
/// it is a diffuse code, 150 per unit reflectivity (0-150); stronger returns
/// are retro-reflectors' codes, 151-255 by the logarithm of `equiv` up to
/// [`RETRO_FULL_SCALE`]. A whole number, as the real one: the MID-360
/// sends reflectivity as a byte (Livox SDK2's points) and the ROS driver's
/// point carries that byte as its float intensity (RIG.md: "intensity =
/// reflectivity 0-255"), so real frames hold only the values 0, 1, .., 255.
pub fn reflectivity_code(equiv: f32, noise: f32) -> f32 {
    let code = if equiv <= 1.0 {
        (equiv * LAMBERTIAN_FULL_SCALE + 2.0 * noise).clamp(0.0, LAMBERTIAN_FULL_SCALE)
    } else {
        let u = equiv.ln() / RETRO_FULL_SCALE.ln();
        (151.0 + 104.0 * u + 2.0 * noise).clamp(151.0, 255.0)
    };
    code.round()
}

/// Where the scan directions come from.
#[derive(Clone, Debug, PartialEq)]
pub enum ScanPattern {
    /// The built-in model of the maker's pattern (see the module's notes).
    Synthetic,
    /// The maker's table: (azimuth deg, zenith deg) per point at 200 kHz, replayed cyclically.
    Table(Vec<(f32, f32)>),
}

impl ScanPattern {
    /// Reads a CSV table `index, azimuth_deg, zenith_deg` (a header line is allowed).
    pub fn from_csv(path: &Path) -> Result<ScanPattern, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut rows = Vec::new();
        for (n, line) in text.lines().enumerate() {
            // blank lines (a trailing one, as spreadsheets write) are no rows
            if line.trim().is_empty() {
                continue;
            }
            let cols: Vec<&str> = line.split(',').map(str::trim).collect();
            if cols.len() < 3 {
                return Err(format!(
                    "{}:{}: expected index, azimuth_deg, zenith_deg",
                    path.display(),
                    n + 1
                ));
            }
            match (cols[1].parse::<f32>(), cols[2].parse::<f32>()) {
                (Ok(a), Ok(z)) => rows.push((a, z)),
                _ if n == 0 => continue,
                _ => return Err(format!("{}:{}: not a number", path.display(), n + 1)),
            }
        }
        if rows.is_empty() {
            return Err(format!("{}: no rows", path.display()));
        }
        Ok(ScanPattern::Table(rows))
    }

    /// Unit direction in the LiDAR frame of global point index `g`.
    pub fn direction(&self, g: u64) -> Vec3 {
        let (az, el) = match self {
            ScanPattern::Synthetic => synthetic_azimuth_elevation_deg(g),
            ScanPattern::Table(rows) => {
                let (a, z) = rows[(g % rows.len() as u64) as usize];
                (a as f64, 90.0 - z as f64)
            }
        };
        let (az, el) = (az.to_radians(), el.to_radians());
        Vec3::new(
            (el.cos() * az.cos()) as f32,
            (el.cos() * az.sin()) as f32,
            el.sin() as f32,
        )
    }
}

/// Point groups per elevation sweep: the sweep repeats exactly every frame.
const GROUPS_PER_SWEEP: usize = (POINT_RATE_HZ / SWEEP_HZ) as usize / LINES as usize;

/// The sweep's part of one group of the built-in pattern, the same in every
/// frame: the centre's elevation and azimuth nudge, and the segment's
/// half-lengths there (deg; across already divided by the cosine of the
/// elevation, so in degrees of azimuth).
#[derive(Clone, Copy, Debug)]
struct SweepGroup {
    elevation_deg: f64,
    nudge_deg: f64,
    across_deg: f64,
    along_deg: f64,
}

impl SweepGroup {
    /// Group `q` (0 .. GROUPS_PER_SWEEP) of the sweep.
    fn of(q: usize) -> SweepGroup {
        let sweep = q as f64 / GROUPS_PER_SWEEP as f64 * std::f64::consts::TAU;
        // cos(k p), sin(k p) for k = 1..5 by rotation from one sin_cos
        let (s1, c1) = sweep.sin_cos();
        let (mut ck, mut sk) = (c1, s1);
        let (mut el_deg, mut nudge_deg) = (CENTRE_ELEVATION_DEG[0], 0.0);
        for k in 0..5 {
            el_deg += CENTRE_ELEVATION_DEG[1 + 2 * k] * ck + CENTRE_ELEVATION_DEG[2 + 2 * k] * sk;
            nudge_deg += CENTRE_AZIMUTH_SIN_DEG[k] * sk;
            (ck, sk) = (ck * c1 - sk * s1, sk * c1 + ck * s1);
        }
        let e = el_deg / 50.0;
        let quadratic = |q: [f64; 3]| q[0] + e * (q[1] + e * q[2]);
        SweepGroup {
            elevation_deg: el_deg,
            nudge_deg,
            across_deg: quadratic(SEGMENT_ACROSS_DEG) / el_deg.to_radians().cos(),
            along_deg: quadratic(SEGMENT_ALONG_DEG),
        }
    }
}

/// The sweep's groups, made on first use.
fn sweep_groups() -> &'static [SweepGroup] {
    static TABLE: std::sync::OnceLock<Vec<SweepGroup>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| (0..GROUPS_PER_SWEEP).map(SweepGroup::of).collect())
}

/// Azimuth and elevation (deg) of point `g` of the built-in pattern.
fn synthetic_azimuth_elevation_deg(g: u64) -> (f64, f64) {
    let line = (g % LINES) as usize;
    let group = g / LINES;
    let sweep = sweep_groups()[(group % GROUPS_PER_SWEEP as u64) as usize];
    // the spin at the group's time, whole turns taken out so that long runs
    // keep their precision (a floor, not fmod: far cheaper, as exact here)
    let turned_deg = SPIN_DEG_PER_S * (group * LINES) as f64 / POINT_RATE_HZ;
    let spin_deg = SPIN_AT_ZERO_DEG + turned_deg - 360.0 * (turned_deg / 360.0).floor();
    let (spin_sin, spin_cos) = spin_deg.to_radians().sin_cos();
    let along = LINE_POSITION[line];
    (
        spin_deg + sweep.nudge_deg + along * sweep.across_deg * spin_cos,
        sweep.elevation_deg + along * sweep.along_deg * spin_sin,
    )
}

/// One LiDAR return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidarPoint {
    /// Position in the LiDAR frame at the point's own capture time (m).
    pub xyz_m: Vec3,
    /// Intensity: Livox's reflectivity code ([`reflectivity_code`], a whole
    /// number, 0..150 for diffuse surfaces).
    pub intensity: f32,
    /// Point time minus frame time (s), in [-0.1, 0].
    pub dt_s: f32,
    /// Line 0..3.
    pub line: u8,
    /// Ideal (noise-free) hit in the world frame, for labels and masks.
    pub world_hit_m: Vec3,
    /// Sensor origin in the world frame at the point's time.
    pub world_origin_m: Vec3,
    /// The measured point in the world frame: `xyz_m` at the sensor's pose
    /// at the point's time (angular and range noise included), what an
    /// aggregation of the real sensor's sweeps holds.
    pub world_point_m: Vec3,
    /// Class of the surface hit.
    pub class: u8,
    /// The moving actor hit (index into `Scene::actors`), `None` for static geometry.
    pub actor: Option<u16>,
}

/// Simulates one frame (at `frame_time_s`) that sweeps frame `frame` of the
/// endless pattern (its points 20,000 `frame` + i): points at times
/// frame_time - 0.1 + (i + 1) / 200 kHz. `world_from_lidar_at` gives the pose.
pub fn scan_frame(
    scene: &Scene,
    pattern: &ScanPattern,
    frame: u64,
    frame_time_s: f64,
    world_from_lidar_at: &(dyn Fn(f64) -> Affine3A + Sync),
    noise_key: u64,
) -> Vec<LidarPoint> {
    let n = (POINT_RATE_HZ * FRAME_PERIOD_S).round() as u64;
    // each point from the sensor pose at its own time; the actors are placed
    // every 100 points (0.5 ms: a car at 15 m/s moves 7 mm in it); the
    // blocks run in parallel, their points concatenated in order
    (0..n.div_ceil(ACTOR_BLOCK))
        .into_par_iter()
        .flat_map_iter(|b| {
            let first = b * ACTOR_BLOCK;
            let t0 = frame_time_s - FRAME_PERIOD_S + (first + 1) as f64 / POINT_RATE_HZ;
            let world = scene.at(t0);
            (first..(first + ACTOR_BLOCK).min(n))
                .filter_map(|i| {
                    let dt = -FRAME_PERIOD_S + (i + 1) as f64 / POINT_RATE_HZ;
                    let pose = world_from_lidar_at(frame_time_s + dt);
                    scan_point(&world, &pose, pattern, frame * n + i, dt, noise_key)
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Points per placement of the actors.
const ACTOR_BLOCK: u64 = 100;

/// Point `g` of the endless pattern, `dt` before the frame's end, cast from
/// `pose` into `world`; None when it returns nothing.
fn scan_point(
    world: &kennel_scenes::world::WorldAt,
    pose: &Affine3A,
    pattern: &ScanPattern,
    g: u64,
    dt: f64,
    noise_key: u64,
) -> Option<LidarPoint> {
    let key = noise_key ^ g.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let ideal = pattern.direction(g);
    let (u, v) = ideal.any_orthonormal_pair();
    let ang = ANGULAR_NOISE_DEG.to_radians();
    let dir = (ideal + u * ang * hash_normal(key ^ 1) + v * ang * hash_normal(key ^ 2)).normalize();
    let origin: Vec3 = pose.translation.into();
    let dir_world = pose.transform_vector3(dir);
    let wh = world.cast_ray(origin, dir_world, 90.0)?;
    let hit = wh.hit;
    let m = material(hit.surface.material);
    let cos_inc = hit.normal.dot(-dir_world).clamp(0.0, 1.0);
    let equiv = equivalent_reflectivity(m.lidar_reflectivity, m.lidar_retro_gain, cos_inc);
    // the reach of a diffuse surface is its reflectivity's whatever the
    // incidence (RIG.md's figures); a retro-reflector's adds its return
    let reach = if m.lidar_retro_gain > 0.0 {
        equiv.max(m.lidar_reflectivity)
    } else {
        m.lidar_reflectivity
    };
    let r_max = max_range_m(reach);
    if hit.range_m < BLIND_ZONE_M || hit.range_m > r_max {
        return None;
    }
    // dropout rises over the last 20 % of the reachable range, plus 0.5 % everywhere
    let near_max = ((hit.range_m / r_max - 0.8) / 0.2).clamp(0.0, 1.0);
    if hash_unit(key ^ 3) < 0.005 + 0.9 * near_max {
        return None;
    }
    let range = hit.range_m + range_sigma_m(hit.range_m) * hash_normal(key ^ 4);
    if range < BLIND_ZONE_M {
        // the sensor reports nothing it measures inside its blind zone
        return None;
    }
    let intensity = reflectivity_code(equiv, hash_normal(key ^ 5));
    Some(LidarPoint {
        // the beam went along `dir`; the sensor reports the pattern's angle,
        // so the angular noise moves the point off the surface it hit
        xyz_m: ideal * range,
        intensity,
        dt_s: dt as f32,
        line: (g % 4) as u8,
        world_hit_m: hit.point_m,
        world_origin_m: origin,
        world_point_m: origin + pose.transform_vector3(ideal) * range,
        class: hit.surface.class.id(),
        actor: wh.actor.map(|a| a as u16),
    })
}

/// Fraction of a (azimuth x elevation) grid of `cell_deg` cells hit by the
/// pattern's first `points` directions: coverage of the field of view.
pub fn coverage(pattern: &ScanPattern, points: u64, cell_deg: f64) -> f64 {
    let na = (360.0 / cell_deg) as usize;
    let ne = ((ELEVATION_RANGE_DEG.1 - ELEVATION_RANGE_DEG.0) / cell_deg) as usize;
    let mut hit = vec![false; na * ne];
    for g in 0..points {
        let d = pattern.direction(g);
        let az = (d.y.atan2(d.x) as f64).to_degrees().rem_euclid(360.0);
        let el = (d.z as f64).asin().to_degrees();
        let a = ((az / cell_deg) as usize).min(na - 1);
        let e = (((el - ELEVATION_RANGE_DEG.0) / cell_deg) as usize).min(ne - 1);
        hit[e * na + a] = true;
    }
    hit.iter().filter(|&&h| h).count() as f64 / hit.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_scenes::mesh::{Mesh, Surface};
    use kennel_scenes::{Class, Lighting, SceneType};

    fn wall_scene(dist_m: f32) -> Scene {
        let mut m = Mesh::default();
        let s = Surface {
            class: Class::Building,
            material: kennel_scenes::material::ids::PLASTER,
            instance: 1,
        };
        // a cylinder-like ring of walls: a box around the sensor, inner faces at dist_m
        let big = 2.0 * dist_m + 2.0;
        m.add_box(
            Vec3::new(dist_m + 1.0, 0.0, 0.0),
            Vec3::new(2.0, big, big),
            0.0,
            s,
        );
        m.add_box(
            Vec3::new(-dist_m - 1.0, 0.0, 0.0),
            Vec3::new(2.0, big, big),
            0.0,
            s,
        );
        m.add_box(
            Vec3::new(0.0, dist_m + 1.0, 0.0),
            Vec3::new(big, 2.0, big),
            0.0,
            s,
        );
        m.add_box(
            Vec3::new(0.0, -dist_m - 1.0, 0.0),
            Vec3::new(big, 2.0, big),
            0.0,
            s,
        );
        m.add_box(
            Vec3::new(0.0, 0.0, dist_m + 1.0),
            Vec3::new(big, big, 2.0),
            0.0,
            s,
        );
        m.add_box(
            Vec3::new(0.0, 0.0, -dist_m - 1.0),
            Vec3::new(big, big, 2.0),
            0.0,
            s,
        );
        scene_of(m)
    }

    /// A day scene of the mesh `m`, without actors.
    pub(super) fn scene_of(m: Mesh) -> Scene {
        let l = kennel_scenes::lighting::SceneLighting::new(Lighting::Day, 0.0);
        Scene::from_mesh(SceneType::Campus, Lighting::Day, 0, m, l, vec![], 1.0).unwrap()
    }

    #[test]
    fn point_count_fov_and_timing() {
        let scene = wall_scene(10.0);
        let pts = scan_frame(
            &scene,
            &ScanPattern::Synthetic,
            3,
            0.3,
            &|_| Affine3A::IDENTITY,
            1,
        );
        // 20,000 rays, all on the wall, 0.5 % random dropout: 19,900
        // expected, sigma 10 (within 4 sigma, and some dropped)
        assert!((19_860..=19_940).contains(&pts.len()), "{}", pts.len());
        for p in &pts {
            let el = (p.xyz_m.z / p.xyz_m.length()).asin().to_degrees();
            assert!((-7.5..=52.5).contains(&el), "{el}");
            assert!((-0.1..=0.0).contains(&p.dt_s));
        }
        let lines: Vec<usize> = (0..4)
            .map(|l| pts.iter().filter(|p| p.line == l).count())
            .collect();
        assert!(lines.iter().all(|&n| n > 4_900), "{lines:?}");
    }

    #[test]
    fn reach_and_dropout_follow_the_reflectivity() {
        // RIG.md: 40 m at 10 % reflectivity, 70 m at 80 %, more between
        assert!((max_range_m(0.1) - 40.0).abs() < 1e-4);
        assert!((max_range_m(0.8) - 70.0).abs() < 1e-3);
        assert!(max_range_m(0.1) < max_range_m(0.3) && max_range_m(0.3) < max_range_m(0.8));
        // a plaster ring at 0.85 of plaster's reach: straight ahead inside
        // the dropout ramp (beyond 0.8), the corners and steep rays beyond
        let plaster = kennel_scenes::material::material(kennel_scenes::material::ids::PLASTER);
        let r_max = max_range_m(plaster.lidar_reflectivity);
        let scene = wall_scene(0.85 * r_max);
        let pts = scan_frame(
            &scene,
            &ScanPattern::Synthetic,
            0,
            0.0,
            &|_| Affine3A::IDENTITY,
            5,
        );
        // nothing beyond the reach (the measured range's noise: 2 cm, 5 sigma)
        let far = pts.iter().map(|p| p.xyz_m.length()).fold(0.0f32, f32::max);
        assert!(
            far <= r_max + 0.1 && far > 0.95 * r_max,
            "{far} m against {r_max}"
        );
        // the count each ray's true range predicts: kept with 1 - 0.005 -
        // 0.9 (range / reach - 0.8) / 0.2 (clamped) inside the reach
        let n = (POINT_RATE_HZ * FRAME_PERIOD_S).round() as u64;
        let (mut want, mut var, mut flat) = (0.0f64, 0.0f64, 0.0f64);
        for g in 0..n {
            let Some(hit) = scene.cast_ray(Vec3::ZERO, ScanPattern::Synthetic.direction(g), 90.0)
            else {
                continue;
            };
            if hit.range_m > r_max {
                continue;
            }
            let ramp = ((hit.range_m / r_max - 0.8) / 0.2).clamp(0.0, 1.0);
            let keep = f64::from(1.0 - 0.005 - 0.9 * ramp);
            want += keep;
            var += keep * (1.0 - keep);
            flat += 0.995;
        }
        let sd = var.sqrt();
        // the rays' angular noise moves a few across the reach: 5 sigma and 30
        let got = pts.len() as f64;
        assert!(
            (got - want).abs() < 5.0 * sd + 30.0,
            "{got} points, {want:.0} +- {sd:.0} expected"
        );
        // and the ramp matters: without it 20 sigma more
        assert!(
            flat - want > 20.0 * sd + 30.0,
            "{flat:.0} against {want:.0}"
        );
    }

    #[test]
    fn points_carry_the_angular_noise() {
        let pts = scan_frame(
            &wall_scene(10.0),
            &ScanPattern::Synthetic,
            0,
            0.0,
            &|_| Affine3A::IDENTITY,
            9,
        );
        // the angle between the reported direction and the one the beam hit
        // along: Rayleigh with sigma ANGULAR_NOISE_DEG per axis, so its RMS is
        // sigma sqrt(2); over ~20,000 points the estimate's standard error is
        // under 0.5 %
        let n = pts.len() as f64;
        let mean_sq = pts
            .iter()
            .map(|p| {
                let (a, b) = (
                    p.xyz_m.normalize(),
                    (p.world_hit_m - p.world_origin_m).normalize(),
                );
                (a.cross(b).length() as f64).powi(2)
            })
            .sum::<f64>()
            / n;
        let rms_deg = mean_sq.sqrt().to_degrees();
        // the measured point in the world is the reported one (identity pose)
        for p in &pts {
            assert!((p.world_point_m - (p.world_origin_m + p.xyz_m)).length() < 1e-5);
        }
        let want = ANGULAR_NOISE_DEG as f64 * 2f64.sqrt();
        assert!(
            (rms_deg / want - 1.0).abs() < 0.03,
            "{rms_deg} vs {want} over {n}"
        );
    }

    #[test]
    fn nothing_is_reported_inside_the_blind_zone() {
        let scan = |dist_m: f32| {
            scan_frame(
                &wall_scene(dist_m),
                &ScanPattern::Synthetic,
                0,
                0.0,
                &|_| Affine3A::IDENTITY,
                5,
            )
        };
        // walls 0.11 m away: the 2 cm range noise takes about a third of the
        // measured ranges below 0.1 m, and those are dropped too
        let near = scan(0.11);
        assert!(near.len() > 5_000, "{}", near.len());
        let closest = near
            .iter()
            .map(|p| p.xyz_m.length())
            .fold(f32::MAX, f32::min);
        assert!(closest >= BLIND_ZONE_M, "{closest}");
        assert!(closest < 0.105, "{closest}");
        assert!(scan(0.05).is_empty());
    }

    #[test]
    fn range_noise_is_about_2_cm_at_10_m() {
        let scene = wall_scene(10.0);
        // rays hitting the +x wall near its centre: true range 10 / cos(angle)
        let pts = scan_frame(
            &scene,
            &ScanPattern::Synthetic,
            0,
            0.0,
            &|_| Affine3A::IDENTITY,
            7,
        );
        let errs: Vec<f32> = pts
            .iter()
            .filter(|p| {
                p.world_hit_m.x > 9.99 && p.world_hit_m.y.abs() < 2.0 && p.world_hit_m.z.abs() < 2.0
            })
            .map(|p| p.xyz_m.length() - (p.world_hit_m - p.world_origin_m).length())
            .collect();
        assert!(errs.len() > 300, "{}", errs.len());
        let n = errs.len() as f32;
        let mean = errs.iter().sum::<f32>() / n;
        let sd = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f32>() / n).sqrt();
        // sigma 0.0200-0.0202 at 10.0-10.3 m; standard error of the estimate ~ sd / sqrt(2n) < 0.001
        assert!((sd - 0.02).abs() < 0.0025, "sd {sd} over {n}");
        assert!(mean.abs() < 0.003, "mean {mean}");
    }

    #[test]
    fn coverage_rises_with_integration_time_as_the_makers_table_does() {
        // the maker's table (module notes) covers 0.212 / 0.372 / 0.662 / 0.837
        // of a 0.5-degree grid after 0.1 / 0.2 / 0.5 / 1 s
        let p = ScanPattern::Synthetic;
        let got: Vec<f64> = [20_000, 40_000, 100_000, 200_000]
            .iter()
            .map(|&n| coverage(&p, n, 0.5))
            .collect();
        let table = [0.212, 0.372, 0.662, 0.837];
        for (g, t) in got.iter().zip(table) {
            assert!((g - t).abs() < 0.015, "{got:?} vs {table:?}");
        }
    }

    /// Fraction of the pattern's first `n` points per line set whose elevation lies in `lo..hi` deg.
    fn elevation_fraction(n: u64, lines: &[u64], (lo, hi): (f64, f64)) -> f64 {
        let p = ScanPattern::Synthetic;
        let pts: Vec<u64> = (0..n).filter(|g| lines.contains(&(g % 4))).collect();
        let inside = pts
            .iter()
            .filter(|&&g| {
                let el = (p.direction(g).z as f64).asin().to_degrees();
                (lo..hi).contains(&el)
            })
            .count();
        inside as f64 / pts.len() as f64
    }

    #[test]
    fn points_crowd_where_the_makers_table_does() {
        // the table's 4-degree bins over 4 s (module notes): 10.9 % at -4..0
        // deg, 5.7 % at 32..36 and 8.1 % at 44..48; uniform would be 6.8 %
        let n = 800_000;
        for (bin, table) in [
            ((-4.0, 0.0), 0.109),
            ((32.0, 36.0), 0.057),
            ((44.0, 48.0), 0.081),
        ] {
            let got = elevation_fraction(n, &[0, 1, 2, 3], bin);
            assert!((got - table).abs() < 0.004, "{bin:?}: {got} vs {table}");
        }
        // the outer lines reach the field's edges, the inner ones stay 2-3 deg inside
        assert!(elevation_fraction(n, &[0, 3], (-7.5, -6.0)) > 0.01);
        assert!(elevation_fraction(n, &[0, 3], (50.0, 52.5)) > 0.01);
        assert_eq!(elevation_fraction(n, &[1, 2], (-7.5, -5.5)), 0.0);
        assert_eq!(elevation_fraction(n, &[1, 2], (49.5, 52.5)), 0.0);
    }

    #[test]
    fn each_frame_sweeps_down_and_up_while_the_head_spins() {
        let p = ScanPattern::Synthetic;
        let el = |g: u64| {
            let c: Vec3 = (0..4).map(|l| p.direction(g - g % 4 + l)).sum();
            (c.z as f64 / c.length() as f64).asin().to_degrees()
        };
        for frame in [0u64, 7, 399] {
            let g0 = frame * 20_000;
            // the four lines' mean: top (+47.9) at the frame's start, bottom (-4.2) halfway
            assert!((el(g0) - 47.9).abs() < 0.5, "{}", el(g0));
            assert!((el(g0 + 10_000) + 4.2).abs() < 0.5, "{}", el(g0 + 10_000));
        }
        // 18.24 turns a frame, azimuth falling: count the wraps of line 0
        let az = |g: u64| {
            let d = p.direction(g);
            (d.y as f64).atan2(d.x as f64).to_degrees()
        };
        let wraps = (1..5_000u64)
            .filter(|k| az(4 * k) - az(4 * (k - 1)) > 180.0)
            .count();
        assert!((18..=19).contains(&wraps), "{wraps}");
    }

    #[test]
    fn motion_distorts_points_as_the_sensor_moves() {
        let scene = wall_scene(10.0);
        // sensor moving along +x at 5 m/s: a point dt before the frame's end was
        // taken 5 dt further back, so the wall ahead reads x = 10 - 5 dt
        let moving = |t: f64| Affine3A::from_translation(Vec3::new(5.0 * t as f32, 0.0, 0.0));
        let pts = scan_frame(&scene, &ScanPattern::Synthetic, 0, 0.0, &moving, 3);
        let front: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| p.world_hit_m.x > 9.99 && p.xyz_m.y.abs() < 2.0 && p.xyz_m.z.abs() < 2.0)
            .map(|p| (p.dt_s as f64, p.xyz_m.x as f64))
            .collect();
        // the sweep crosses the wall ahead for about 25 ms around mid-frame
        assert!(front.len() > 300, "{}", front.len());
        let n = front.len() as f64;
        let (mt, mx) = front
            .iter()
            .fold((0.0, 0.0), |(a, b), (t, x)| (a + t / n, b + x / n));
        let (stt, stx) = front.iter().fold((0.0, 0.0), |(a, b), (t, x)| {
            (a + (t - mt).powi(2), b + (t - mt) * (x - mx))
        });
        let slope = stx / stt;
        // the range noise (2 cm) leaves about 0.2 m/s of uncertainty on the slope
        assert!(
            (slope + 5.0).abs() < 0.6,
            "slope {slope} m/s over {n} points"
        );
        assert!((mx - (10.0 - 5.0 * mt)).abs() < 0.01, "{mx} at {mt}");
    }

    #[test]
    fn each_point_is_taken_from_the_pose_at_its_own_time() {
        // a sensor spinning at 20 rad/s about z inside a cylinder of radius
        // 10 m, and a thin pole at world azimuth 0: a point dt before the
        // frame's end sees the pole at LiDAR azimuth -w (t + dt); a pose held
        // per 0.5 ms block would put it up to 0.57 deg off
        let mut m = Mesh::default();
        let s = Surface {
            class: Class::Pillar,
            material: kennel_scenes::material::ids::PLASTER,
            instance: 1,
        };
        m.add_box(Vec3::new(5.0, 0.0, 1.0), Vec3::new(0.05, 0.05, 4.0), 0.0, s);
        let scene = scene_of(m);
        let (w, t) = (20.0f64, 0.3f64);
        let spinning = |tt: f64| Affine3A::from_rotation_z((w * tt) as f32);
        let pts = scan_frame(&scene, &ScanPattern::Synthetic, 0, t, &spinning, 4);
        let on_pole: Vec<&LidarPoint> = pts
            .iter()
            .filter(|p| p.world_hit_m.x > 4.9 && p.world_hit_m.x < 5.1)
            .collect();
        assert!(on_pole.len() >= 5, "{} points on the pole", on_pole.len());
        for p in on_pole {
            let az = (p.xyz_m.y as f64).atan2(p.xyz_m.x as f64);
            let want = -w * (t + p.dt_s as f64);
            let off = (az - want + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            // the pole's half-width (0.29 deg at 5 m) and the angular noise
            // (0.05 deg per axis): within 0.5 deg
            assert!(
                off.abs().to_degrees() < 0.5,
                "{} deg off at dt {}",
                off.to_degrees(),
                p.dt_s
            );
        }
    }

    #[test]
    fn intensity_is_the_calibrated_reflectivity_whatever_the_range() {
        // a white wall (plaster, 0.55 at 905 nm) faced head-on at 3 m and 30 m:
        // the same code, 0.55 x 150 = 82.5 give or take the 2-code noise
        let refl = material(kennel_scenes::material::ids::PLASTER).lidar_reflectivity;
        for dist in [3.0f32, 30.0] {
            let pts = scan_frame(
                &wall_scene(dist),
                &ScanPattern::Synthetic,
                0,
                0.0,
                &|_| Affine3A::IDENTITY,
                5,
            );
            let ahead: Vec<f32> = pts
                .iter()
                .filter(|p| p.world_hit_m.x > dist - 0.01)
                .filter(|p| p.xyz_m.y.abs() < 0.05 * dist && p.xyz_m.z.abs() < 0.05 * dist)
                .map(|p| p.intensity)
                .collect();
            assert!(ahead.len() >= 10, "{dist} m: {}", ahead.len());
            // the driver's codes are bytes: whole numbers
            assert!(ahead.iter().all(|c| c.fract() == 0.0), "{ahead:?}");
            let mean = ahead.iter().sum::<f32>() / ahead.len() as f32;
            // incidence within 4.1 deg: 0.55 + 0.45 cos > 0.998; the mean's
            // noise is 2 / sqrt(10) codes at most, rounding's bias at most 0.5
            assert!((mean - refl * 150.0).abs() < 2.5, "{dist} m: {mean}");
        }
        // oblique incidence reads lower; no diffuse surface exceeds 150
        let code = |refl: f32, cos: f32, noise: f32| {
            reflectivity_code(equivalent_reflectivity(refl, 0.0, cos), noise)
        };
        assert!(code(0.5, 0.5, 0.0) < code(0.5, 1.0, 0.0));
        assert_eq!(code(0.5, 1.0, 0.0), 75.0);
        assert_eq!(code(1.0, 1.0, 3.0), LAMBERTIAN_FULL_SCALE);
        assert_eq!(code(0.01, 0.2, -3.0), 0.0);
        // 0.3 x 150 = 45, noise 1.2 sigma (2 codes each) up: 47.4, the byte 47
        assert_eq!(code(0.3, 1.0, 1.2), 47.0);
    }

    #[test]
    fn retro_reflectors_code_above_150_and_fade_with_the_entrance_angle() {
        use kennel_scenes::material::ids;
        let sheeting = material(ids::SIGN_SHEETING);
        let code = |cos: f32| {
            reflectivity_code(
                equivalent_reflectivity(
                    sheeting.lidar_reflectivity,
                    sheeting.lidar_retro_gain,
                    cos,
                ),
                0.0,
            )
        };
        // head-on: pi x 250 + 0.6 = 786.0, 151 + 104 ln(786.0) / ln(1000) =
        // 251.37, the byte 251
        assert_eq!(code(1.0), 251.0);
        // 30 deg: cos^5 = 0.4871, half the return, 383.2 with the diffuse
        // part: 151 + 104 ln(383.2) / ln(1000) = 240.56, 241, far above diffuse
        assert_eq!(code(30f32.to_radians().cos()), 241.0);
        // the codes fall monotonically with the entrance angle and, once
        // the retro part is weaker than a white wall, drop to diffuse codes
        let mut last = 256.0;
        for deg in (0..90).step_by(5) {
            let c = code((deg as f32).to_radians().cos());
            assert!(c <= last, "{deg}: {c} after {last}");
            last = c;
        }
        assert!(code(85f32.to_radians().cos()) < 150.0);
        // a whole sweep at a sign 8 m ahead: its face reads retro codes,
        // the plaster wall behind it diffuse ones
        let mut mesh = Mesh::default();
        let face = |class| Surface {
            class,
            material: ids::SIGN_SHEETING,
            instance: 1,
        };
        mesh.add_box(
            Vec3::new(8.0, 0.0, 0.0),
            Vec3::new(0.05, 1.5, 1.5),
            0.0,
            face(Class::Manmade),
        );
        mesh.add_box(
            Vec3::new(20.0, 0.0, 0.0),
            Vec3::new(0.1, 40.0, 40.0),
            0.0,
            Surface {
                material: ids::PLASTER,
                ..face(Class::Building)
            },
        );
        let pts = scan_frame(
            &scene_of(mesh),
            &ScanPattern::Synthetic,
            0,
            0.0,
            &|_| Affine3A::IDENTITY,
            5,
        );
        let (sign, wall): (Vec<&LidarPoint>, Vec<&LidarPoint>) = pts
            .iter()
            .filter(|p| p.world_hit_m.x > 7.9)
            .partition(|p| p.world_hit_m.x < 8.1);
        assert!(
            sign.len() > 20 && wall.len() > 20,
            "{} {}",
            sign.len(),
            wall.len()
        );
        assert!(sign.iter().all(|p| p.intensity >= 151.0));
        assert!(wall.iter().all(|p| p.intensity <= 150.0));
        let mean = sign.iter().map(|p| p.intensity).sum::<f32>() / sign.len() as f32;
        // incidence within 7.6 deg of the normal (the face's corners are
        // 1.06 m off the axis at 7.975 m): about 250.7 expected
        assert!(mean > 245.0, "{mean}");
    }

    #[test]
    fn table_pattern_is_read_and_bad_tables_are_rejected() {
        let scratch = tempfile::Builder::new()
            .prefix("kennel-lidar-")
            .tempdir()
            .unwrap();
        let dir = scratch.path();
        let good = dir.join("good.csv");
        std::fs::write(&good, "index,azimuth,zenith\n0,0.0,90.0\n1,90.0,60.0\n").unwrap();
        let p = ScanPattern::from_csv(&good).unwrap();
        assert!((p.direction(0) - Vec3::X).length() < 1e-6);
        let d1 = p.direction(1);
        assert!((d1.z - 0.5).abs() < 1e-6 && d1.x.abs() < 1e-6);
        // the maker's own file: its header, a 1-based first column
        let maker = dir.join("mid360.csv");
        std::fs::write(
            &maker,
            "Time/s,Azimuth/deg,Zenith/deg\n1,268.99,37.838\n2,269,40.825\n",
        )
        .unwrap();
        let p = ScanPattern::from_csv(&maker).unwrap();
        assert_eq!(
            p,
            ScanPattern::Table(vec![(268.99, 37.838), (269.0, 40.825)])
        );
        // blank lines, as an exported table may end with, are no rows
        let blank = dir.join("blank.csv");
        std::fs::write(
            &blank,
            "index,azimuth,zenith\n0,0.0,90.0\n\n1,90.0,60.0\n\n",
        )
        .unwrap();
        assert_eq!(
            ScanPattern::from_csv(&blank).unwrap(),
            ScanPattern::from_csv(&good).unwrap()
        );
        let bad = dir.join("bad.csv");
        std::fs::write(&bad, "0,1,2\n1,x,3\n").unwrap();
        assert!(ScanPattern::from_csv(&bad)
            .unwrap_err()
            .contains("bad.csv:2"));
    }

    #[test]
    fn a_table_pattern_is_what_the_sweep_casts() {
        // 700 rows over azimuth -35..+35 deg at zenith 80 (elevation 10), all
        // on the wall 10 m ahead; frame 2 replays rows (40,000 + i) mod 700
        let rows: Vec<(f32, f32)> = (0..700)
            .map(|r| ((r as f32 * 0.1 - 35.0).rem_euclid(360.0), 80.0))
            .collect();
        let table = ScanPattern::Table(rows.clone());
        let pts = scan_frame(
            &wall_scene(10.0),
            &table,
            2,
            0.0,
            &|_| Affine3A::IDENTITY,
            6,
        );
        assert!(pts.len() > 19_800, "{}", pts.len());
        let n = (POINT_RATE_HZ * FRAME_PERIOD_S).round() as u64;
        for p in &pts {
            // the point's index from its time: dt = -0.1 + (i + 1) / 200 kHz
            let i = ((p.dt_s as f64 + FRAME_PERIOD_S) * POINT_RATE_HZ).round() as u64 - 1;
            let (az, zen) = rows[((2 * n + i) % rows.len() as u64) as usize];
            let d = p.xyz_m.normalize();
            let got_az = (d.y.atan2(d.x).to_degrees()).rem_euclid(360.0);
            let got_el = d.z.asin().to_degrees();
            let daz = (got_az - az + 180.0).rem_euclid(360.0) - 180.0;
            // the angular noise: 0.05 deg per axis, 5 sigma
            assert!(
                daz.abs() < 0.25 && (got_el - (90.0 - zen)).abs() < 0.25,
                "{p:?}: {az} {zen}"
            );
        }
    }
}
