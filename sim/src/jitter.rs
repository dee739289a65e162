//! The jitter knob: one scale `s` (0 = smooth, 1 = nominal trot, up to 4 =
//! strong) applied to documented sources of body motion in the physics. The
//! body motion itself (roll and yaw at the gait frequency, pitch and heave at
//! twice it, slow terrain motion) comes out of the dynamics; the knob sets how
//! hard the sources drive it.
//!
//! Sources, each growing linearly with `s`:
//! - gait-induced motion: the swing foot's clearance, `SWING_BASE_M` +
//!   `SWING_PER_SCALE_M` * s: higher, faster swings throw more momentum into
//!   the trunk at every support change;
//! - terrain roughness: a seeded micro-relief of `RELIEF_M` * s peak on the
//!   physics ground (terrain.rs), below the voxel size;
//! - actuator noise: a smoothed random offset of `ACTUATOR_NOISE_RAD` * s
//!   (1 sigma, knots at 25 Hz) on every joint target;
//! - payload offset: the sensor mast (`PAYLOAD_KG`) sits `PAYLOAD_OFFSET_M` * s
//!   off the base's centre line (its steady tilt is taken out by the slow
//!   attitude loop, its effect on the dynamics stays).
//!
//! Below `s` = 1 a virtual body stabiliser (a spring-damper wrench pulling the
//! trunk to the nominal pose, weight (1 - s)^3) stands in for a perfectly
//! compensated body: at `s` = 0 the legs still walk in the physics, but the
//! trunk glides. From `s` = 1 on it is off. Scene, route, speed, cadence and
//! every seed are independent of `s`, so a sweep changes only the body motion.
//! The constants are set so that at `s` = 1 the measured motion lands inside
//! RIG.md's plausible trot bands (tests in episode.rs state the figures).

use glam::Vec3;
use kennel_scenes::rng;

/// Body motion at one instant: actual minus nominal.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JitterOffsets {
    pub roll_rad: f32,
    pub pitch_rad: f32,
    pub yaw_rad: f32,
    pub heave_m: f32,
}

/// Swing clearance at s = 0 and its growth per unit of s (m).
pub const SWING_BASE_M: f32 = 0.04;
pub const SWING_PER_SCALE_M: f32 = 0.03;
/// Peak micro-relief of the physics ground at `s` = 1 (m).
pub const RELIEF_M: f32 = 0.007;
/// Joint target noise at `s` = 1, 1 sigma (rad), and its knot rate (Hz).
pub const ACTUATOR_NOISE_RAD: f32 = 0.012;
const ACTUATOR_NOISE_KNOT_HZ: f32 = 25.0;
/// The sensor mast (LiDAR, PAL, thermal, polarization, mounts; estimate) and
/// its offset from the centre line at `s` = 1 (m, base frame; height fixed).
pub const PAYLOAD_KG: f32 = 1.5;
pub const PAYLOAD_OFFSET_M: Vec3 = Vec3::new(0.015, 0.008, 0.0);
pub const PAYLOAD_HEIGHT_M: f32 = 0.12;

/// The sources at one jitter scale.
#[derive(Clone, Debug)]
pub struct JitterSources {
    pub scale: f32,
    seed: u64,
}

impl JitterSources {
    pub fn new(scale: f32, seed: u64) -> JitterSources {
        JitterSources { scale, seed }
    }

    /// Weight of the virtual body stabiliser: (1 - s)^3, 1 at s = 0, 0 from s = 1 on.
    pub fn stabiliser_weight(&self) -> f32 {
        (1.0 - self.scale).clamp(0.0, 1.0).powi(3)
    }

    /// Swing foot clearance (m): higher steps swing the legs harder.
    pub fn swing_clearance_m(&self) -> f32 {
        SWING_BASE_M + SWING_PER_SCALE_M * self.scale
    }

    /// Peak micro-relief of the ground (m).
    pub fn relief_m(&self) -> f32 {
        RELIEF_M * self.scale
    }

    /// Payload mass (kg) and its centre in the base frame (m).
    pub fn payload(&self) -> (f32, Vec3) {
        (
            PAYLOAD_KG,
            PAYLOAD_OFFSET_M * self.scale + Vec3::Z * PAYLOAD_HEIGHT_M,
        )
    }

    /// The actuator noise on joint `j` of `leg` at time `t_s` (rad): cosine
    /// interpolation between seeded normal knots.
    pub fn actuator_noise_rad(&self, leg: usize, j: usize, t_s: f64) -> f32 {
        if self.scale == 0.0 {
            return 0.0;
        }
        let u = (t_s + 10.0) * ACTUATOR_NOISE_KNOT_HZ as f64;
        let k = u.floor();
        let f = (u - k) as f32;
        let key = |k: f64| rng::derive_seed(self.seed, &[100 + (3 * leg + j) as u64, k as u64]);
        let (a, b) = (rng::hash_normal(key(k)), rng::hash_normal(key(k + 1.0)));
        let w = 0.5 - 0.5 * (f * std::f32::consts::PI).cos();
        self.scale * ACTUATOR_NOISE_RAD * (a + (b - a) * w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_source_is_off_at_scale_zero_and_linear_in_it() {
        let z = JitterSources::new(0.0, 5);
        assert_eq!(z.relief_m(), 0.0);
        assert_eq!(z.actuator_noise_rad(1, 2, 3.3), 0.0);
        assert_eq!(z.payload().1, Vec3::Z * PAYLOAD_HEIGHT_M);
        assert_eq!(z.swing_clearance_m(), SWING_BASE_M);
        assert_eq!(z.stabiliser_weight(), 1.0);
        let (a, b) = (JitterSources::new(1.0, 5), JitterSources::new(2.0, 5));
        let n = |s: &JitterSources| s.actuator_noise_rad(1, 2, 3.3);
        assert!((2.0 * n(&a) - n(&b)).abs() < 1e-7);
        assert!((2.0 * a.relief_m() - b.relief_m()).abs() < 1e-7);
        assert!((b.swing_clearance_m() - a.swing_clearance_m() - SWING_PER_SCALE_M).abs() < 1e-7);
        assert_eq!(a.stabiliser_weight(), 0.0);
        assert_eq!(JitterSources::new(0.5, 5).stabiliser_weight(), 0.125);
    }

    #[test]
    fn actuator_noise_has_its_stated_spread() {
        let s = JitterSources::new(1.0, 9);
        let n = 20000;
        let var: f32 = (0..n)
            .map(|k| s.actuator_noise_rad(0, 1, k as f64 * 0.04).powi(2))
            .sum::<f32>()
            / n as f32;
        // sampled on its knots, the noise is the knots' normal values
        let sigma = var.sqrt();
        assert!((sigma - ACTUATOR_NOISE_RAD).abs() < 0.0005, "{sigma}");
    }
}
