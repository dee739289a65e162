//! The jitter model: body motion on top of the smooth nominal trajectory.
//!
//! Sources, each scaled by the one `jitter` knob (0 = smooth, 1 = nominal trot,
//! up to 4 = strong), with amplitudes at the middle of RIG.md's plausible trot
//! bands (estimates; no public Go2 measurement exists):
//! - gait: roll and yaw at the gait frequency f (2.0 deg, 0.75 deg), pitch and
//!   heave at 2f (1.25 deg, 1.0 cm), with seeded phases and a slow +-4 %
//!   cadence variation;
//! - terrain: three slow sinusoids (0.3-1.2 Hz) on roll and pitch (0.4 deg each);
//! - actuator noise: a smoothed random walk on all four (0.15 deg, 1 mm).
//!
//! The nominal route, speed and timing do not depend on the knob, so a sweep
//! over it changes nothing but the body motion.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f32::consts::TAU;

/// Actual minus nominal body motion at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JitterOffsets {
    pub roll_rad: f32,
    pub pitch_rad: f32,
    pub yaw_rad: f32,
    pub heave_m: f32,
}

/// Gait-induced amplitudes at jitter 1 (RIG.md band midpoints).
pub const ROLL_AMPLITUDE_DEG: f32 = 2.0;
pub const PITCH_AMPLITUDE_DEG: f32 = 1.25;
pub const YAW_AMPLITUDE_DEG: f32 = 0.75;
pub const HEAVE_AMPLITUDE_M: f32 = 0.010;
const TERRAIN_AMPLITUDE_DEG: f32 = 0.4;
const NOISE_AMPLITUDE_DEG: f32 = 0.15;
const NOISE_AMPLITUDE_M: f32 = 0.001;
/// Depth and rate of the cadence variation.
const CADENCE_DEPTH: f32 = 0.04;
const CADENCE_HZ: f32 = 0.05;
/// Knots per second of the actuator-noise spline.
const NOISE_KNOT_HZ: f32 = 20.0;

/// A seeded jitter model.
#[derive(Clone, Debug)]
pub struct JitterModel {
    scale: f32,
    gait_hz: f32,
    phases: [f32; 4],
    terrain: [(f32, f32, f32, f32); 3], // (freq, phase roll, phase pitch, weight)
    noise_knots: Vec<[f32; 4]>,
    t0_s: f32,
}

impl JitterModel {
    /// A model for times from `t0_s` over `duration_s`.
    pub fn new(
        scale: f32,
        gait_hz: f32,
        t0_s: f32,
        duration_s: f32,
        rng: &mut ChaCha8Rng,
    ) -> JitterModel {
        let phases = [
            rng.random_range(0.0..TAU),
            rng.random_range(0.0..TAU),
            rng.random_range(0.0..TAU),
            rng.random_range(0.0..TAU),
        ];
        let terrain = [0.3f32, 0.65, 1.2].map(|f| {
            (
                f * rng.random_range(0.9..1.1),
                rng.random_range(0.0..TAU),
                rng.random_range(0.0..TAU),
                rng.random_range(0.6..1.0),
            )
        });
        let n = (duration_s * NOISE_KNOT_HZ).ceil() as usize + 4;
        let noise_knots = (0..n)
            .map(|_| [0; 4].map(|_: i32| rng.random_range(-1.0..1.0f32)))
            .collect();
        JitterModel {
            scale,
            gait_hz,
            phases,
            terrain,
            noise_knots,
            t0_s,
        }
    }

    /// The offsets at time `t_s`.
    pub fn at(&self, t_s: f32) -> JitterOffsets {
        if self.scale == 0.0 {
            return JitterOffsets::default();
        }
        // gait phase with a slow +-4 % cadence variation (0.05 Hz): real trots are not
        // metronomes, and a fixed 2f would alias onto the 10 Hz frames at one phase
        let w = TAU * self.gait_hz * t_s
            + (self.gait_hz * CADENCE_DEPTH / CADENCE_HZ)
                * ((TAU * CADENCE_HZ * t_s + self.phases[0]).sin() - self.phases[0].sin());
        let mut roll = ROLL_AMPLITUDE_DEG * (w + self.phases[0]).sin();
        let mut pitch = PITCH_AMPLITUDE_DEG * (2.0 * w + self.phases[1]).sin();
        let mut yaw = YAW_AMPLITUDE_DEG * (w + self.phases[2]).sin();
        let mut heave = HEAVE_AMPLITUDE_M * (2.0 * w + self.phases[3]).sin();
        for (f, pr, pp, k) in self.terrain {
            roll += TERRAIN_AMPLITUDE_DEG * k * (TAU * f * t_s + pr).sin() / 3.0;
            pitch += TERRAIN_AMPLITUDE_DEG * k * (TAU * f * t_s + pp).sin() / 3.0;
        }
        let n = self.noise(t_s);
        roll += NOISE_AMPLITUDE_DEG * n[0];
        pitch += NOISE_AMPLITUDE_DEG * n[1];
        yaw += NOISE_AMPLITUDE_DEG * n[2];
        heave += NOISE_AMPLITUDE_M * n[3];
        JitterOffsets {
            roll_rad: (roll * self.scale).to_radians(),
            pitch_rad: (pitch * self.scale).to_radians(),
            yaw_rad: (yaw * self.scale).to_radians(),
            heave_m: heave * self.scale,
        }
    }

    /// Smooth (cosine-interpolated) noise in -1..1.
    fn noise(&self, t_s: f32) -> [f32; 4] {
        let u = ((t_s - self.t0_s) * NOISE_KNOT_HZ).max(0.0);
        let i = (u.floor() as usize).min(self.noise_knots.len() - 2);
        let f = (u - i as f32).clamp(0.0, 1.0);
        let s = 0.5 - 0.5 * (f * std::f32::consts::PI).cos();
        let (a, b) = (self.noise_knots[i], self.noise_knots[i + 1]);
        [0, 1, 2, 3].map(|k| a[k] + (b[k] - a[k]) * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rms(m: &JitterModel) -> [f32; 3] {
        let n = 8000;
        let mut acc = [0.0f32; 3];
        for k in 0..n {
            let j = m.at(k as f32 / 200.0);
            acc[0] += j.roll_rad.to_degrees().powi(2);
            acc[1] += j.pitch_rad.to_degrees().powi(2);
            acc[2] += j.heave_m.powi(2);
        }
        acc.map(|a| (a / n as f32).sqrt())
    }

    #[test]
    fn zero_scale_is_smooth_and_rms_grows_with_scale() {
        let make = |s: f32| JitterModel::new(s, 2.5, -0.2, 40.5, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(rms(&make(0.0)), [0.0; 3]);
        let r1 = rms(&make(1.0));
        // a sinusoid of amplitude A has RMS A / sqrt(2): roll 2.0 deg -> 1.41 deg, plus small extras
        assert!((1.3..1.6).contains(&r1[0]), "roll rms {}", r1[0]);
        assert!((0.8..1.05).contains(&r1[1]), "pitch rms {}", r1[1]);
        assert!((0.0065..0.0080).contains(&r1[2]), "heave rms {}", r1[2]);
        let mut last = [0.0; 3];
        for s in [0.0, 0.5, 1.0, 2.0, 4.0] {
            let r = rms(&make(s));
            for a in 0..3 {
                assert!(r[a] >= last[a]);
            }
            last = r;
        }
    }
}
