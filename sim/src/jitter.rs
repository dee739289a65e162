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
//!   attitude loop, its effect on the dynamics stays);
//! - the trot's sway: the controller's body target rocks with the gait
//!   (`SWAY_AMPLITUDE` * s: roll and yaw at f, pitch and bob at 2f), as a
//!   trot's alternating supports rock a real trunk; the stance legs drive it
//!   and the physics shapes it. It grows to `s` = `SWAY_SCALE_MAX` and is
//!   held beyond (the only source that is not linear in `s`), fades out
//!   between 1.0 and 1.5 m/s (`SWAY_FADE_MPS`: the legs cannot hold the
//!   rocking trunk at speed), and belongs to the trot only.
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

/// The trot's body sway at `s` = 1, the controller's body target swinging
/// with the gait (roll and yaw at f, pitch and bob at 2f): amplitudes (rad,
/// rad, rad, m) and the phases (rad) of pitch, yaw and bob against roll's.
/// A position-controlled trot on legs as stiff as these barely rocks on its
/// own (measured without the sway, 20 s on three scene types: roll 0.46-0.54
/// deg at f, pitch 0.05-0.09 at 2f, yaw 0.50-0.62 at f, bob 0.41-0.52 cm at
/// 2f), where a real trot's alternating diagonal supports rock the trunk by
/// RIG.md's plausible bands; with these targets the measured motion at `s` =
/// 1 lands inside them (roll 1.7-1.8, pitch 1.1, yaw 0.7-0.8 deg, bob
/// 0.7-0.8 cm; the yaw and bob targets are set against the motion the
/// trot makes on its own, hence their phases; tests in episode.rs).
pub const SWAY_AMPLITUDE: [f32; 4] = [SWAY_ROLL_RAD, SWAY_PITCH_RAD, SWAY_YAW_RAD, SWAY_HEAVE_M];
const SWAY_ROLL_RAD: f32 = 0.032;
const SWAY_PITCH_RAD: f32 = 0.0262;
const SWAY_YAW_RAD: f32 = 0.006;
const SWAY_HEAVE_M: f32 = 0.006;
/// The walking speeds (m/s) over which the sway fades out: full up to the
/// first, none from the second. The stance legs cannot hold a rocking trunk
/// at speed: with the full sway the trot fell within seconds at 1.3-1.5 m/s
/// (campus, forest), and at 1.5 m/s with half of it.
pub const SWAY_FADE_MPS: [f32; 2] = [1.0, 1.5];

/// The share of the sway a gait gets at `speed_mps`: the trot's, faded out
/// at speed; none for the walk and the pace, whose supports do not
/// alternate diagonally.
pub fn sway_weight(gait: crate::gait::Gait, speed_mps: f32) -> f32 {
    let [full, none] = SWAY_FADE_MPS;
    match gait {
        crate::gait::Gait::Trot => ((none - speed_mps) / (none - full)).clamp(0.0, 1.0),
        _ => 0.0,
    }
}

/// The scale beyond which the sway stops growing: with it growing on, the
/// trot fell within seconds from `s` = 3 (and from 4 with it held at 1.25 or
/// 1.5); the other sources grow on, and the motion with them (roll at f
/// 1.7, 2.3, 3.1-3.3 deg at `s` = 1, 2, 4).
pub const SWAY_SCALE_MAX: f32 = 1.0;
pub const SWAY_PHASE_RAD: [f32; 3] = [
    std::f32::consts::FRAC_PI_2,
    std::f32::consts::PI,
    std::f32::consts::PI,
];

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

    /// The trot's sway at gait phase `cycle` (cycles): roll, pitch and yaw
    /// (rad, body frame) and the bob (m), scaled by `s`.
    pub fn sway(&self, cycle: f64) -> (Vec3, f32) {
        self.sway_terms(cycle, |_, x| x.sin() as f32)
    }

    /// The sway's share of the scale: `s` up to [`SWAY_SCALE_MAX`], then
    /// held (beyond it the rocking trot falls within seconds; the other
    /// sources grow on).
    pub fn sway_scale(&self) -> f32 {
        self.scale.min(SWAY_SCALE_MAX)
    }

    /// The rates of [`JitterSources::sway`] for a gait at `gait_hz`: roll,
    /// pitch and yaw (rad/s) and the bob (m/s).
    pub fn sway_rate(&self, cycle: f64, gait_hz: f32) -> (Vec3, f32) {
        let omega = std::f32::consts::TAU * gait_hz;
        self.sway_terms(cycle, |k, x| k as f32 * omega * x.cos() as f32)
    }

    /// The sway's four terms, each its amplitude times `wave(k, x)` of its
    /// harmonic k (1 at f, 2 at 2f) and phase x = k 2 pi cycle + its phase.
    fn sway_terms(&self, cycle: f64, wave: impl Fn(f64, f64) -> f32) -> (Vec3, f32) {
        let [roll, pitch, yaw, heave] = SWAY_AMPLITUDE;
        let [p_pitch, p_yaw, p_heave] = SWAY_PHASE_RAD;
        let w = std::f64::consts::TAU * cycle;
        let at = |k: f64, phase: f32| wave(k, k * w + phase as f64);
        let s = self.sway_scale();
        (
            Vec3::new(
                roll * at(1.0, 0.0),
                pitch * at(2.0, p_pitch),
                yaw * at(1.0, p_yaw),
            ) * s,
            heave * at(2.0, p_heave) * s,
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
    fn the_sway_grows_to_its_cap_and_its_rate_is_its_derivative() {
        let at = |s: f32, c: f64| JitterSources::new(s, 5).sway(c);
        assert_eq!(at(0.0, 0.3), (Vec3::ZERO, 0.0));
        // linear up to the cap, held beyond
        let (a, b) = (at(0.5, 0.3), at(1.0, 0.3));
        assert!((b.0 - 2.0 * a.0).length() < 1e-7 && (b.1 - 2.0 * a.1).abs() < 1e-7);
        assert_eq!(at(4.0, 0.3), at(SWAY_SCALE_MAX, 0.3));
        // roll peaks a quarter cycle in at its amplitude; pitch runs at 2f
        let (q, _) = at(1.0, 0.25);
        assert!((q.x - SWAY_AMPLITUDE[0]).abs() < 1e-6, "{q}");
        assert!((at(1.0, 0.1).0.y - at(1.0, 0.6).0.y).abs() < 1e-6);
        // the rate: a central difference at 2.3 Hz
        let (f, c, h) = (2.3f32, 0.37f64, 1e-5f64);
        let s = JitterSources::new(1.0, 5);
        let (rate, bob_rate) = s.sway_rate(c, f);
        let (hi, lo) = (s.sway(c + h), s.sway(c - h));
        let dt = 2.0 * h / f as f64;
        let num = (hi.0 - lo.0) / dt as f32;
        assert!(
            (num - rate).length() < 1e-3 * rate.length().max(1.0),
            "{num} vs {rate}"
        );
        assert!(
            ((hi.1 - lo.1) / dt as f32 - bob_rate).abs() < 1e-4,
            "{bob_rate}"
        );
    }

    #[test]
    fn the_sway_is_the_trots_and_fades_out_at_speed() {
        use crate::gait::Gait;
        assert_eq!(sway_weight(Gait::Trot, 0.5), 1.0);
        assert_eq!(sway_weight(Gait::Trot, 1.0), 1.0);
        assert!((sway_weight(Gait::Trot, 1.25) - 0.5).abs() < 1e-6);
        assert_eq!(sway_weight(Gait::Trot, 1.5), 0.0);
        assert_eq!(sway_weight(Gait::Walk, 0.5), 0.0);
        assert_eq!(sway_weight(Gait::Pace, 1.0), 0.0);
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
