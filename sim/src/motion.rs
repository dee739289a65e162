//! Body-motion statistics of a pose trace: the figures RIG.md's plausible trot
//! bands are stated in (RMS of roll / pitch / yaw, amplitude of the heave),
//! and the amplitudes at the gait frequency f and at 2f, where RIG.md puts a
//! trot's roll and yaw (f) and its pitch and bob (2f).

use crate::episode::PoseSample;

/// The jitter's statistics over the samples at t >= 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyMotion {
    /// Means of the jitter (steady offsets).
    pub roll_mean_deg: f32,
    pub pitch_mean_deg: f32,
    pub heave_mean_m: f32,
    /// RMS about the mean (the oscillation).
    pub roll_rms_deg: f32,
    pub pitch_rms_deg: f32,
    pub yaw_rms_deg: f32,
    pub heave_rms_m: f32,
    /// Heave amplitude: the median over gait cycles of half the heave's range
    /// within the cycle (a "+-a cm bob").
    pub heave_amplitude_m: f32,
    /// Amplitudes of the sinusoids at f and 2f (a "+-a" swing): 2 |mean(x
    /// e^(-2 pi i f t))| over the whole gait cycles from t = 0, so a slow
    /// sway or broadband noise does not count.
    pub roll_at_f_deg: f32,
    pub yaw_at_f_deg: f32,
    pub pitch_at_2f_deg: f32,
    pub heave_at_2f_m: f32,
}

/// The amplitude of `x(t)`'s component at `hz` over `samples` (t, x).
fn amplitude_at(samples: &[(f64, f64)], hz: f64) -> f32 {
    let n = samples.len().max(1) as f64;
    let (mut c, mut s) = (0.0, 0.0);
    for &(t, x) in samples {
        let w = std::f64::consts::TAU * hz * t;
        (c, s) = (c + x * w.cos(), s + x * w.sin());
    }
    (2.0 * c.hypot(s) / n) as f32
}

impl BodyMotion {
    /// Statistics of `trace` for a gait at `gait_hz`.
    pub fn of(trace: &[PoseSample], gait_hz: f32) -> BodyMotion {
        let s: Vec<&PoseSample> = trace.iter().filter(|p| p.t_s >= 0.0).collect();
        if s.is_empty() {
            return BodyMotion::default();
        }
        let n = s.len() as f64;
        let mean_rms = |f: &dyn Fn(&PoseSample) -> f64| {
            let m = s.iter().map(|p| f(p)).sum::<f64>() / n;
            let r = (s.iter().map(|p| (f(p) - m).powi(2)).sum::<f64>() / n).sqrt();
            (m as f32, r as f32)
        };
        let (roll_mean_deg, roll_rms_deg) = mean_rms(&|p| p.jitter.roll_rad.to_degrees() as f64);
        let (pitch_mean_deg, pitch_rms_deg) = mean_rms(&|p| p.jitter.pitch_rad.to_degrees() as f64);
        let (_, yaw_rms_deg) = mean_rms(&|p| p.jitter.yaw_rad.to_degrees() as f64);
        let (heave_mean_m, heave_rms_m) = mean_rms(&|p| p.jitter.heave_m as f64);
        let period_s = 1.0 / gait_hz as f64;
        let mut halves = Vec::new();
        let mut start = 0;
        while start < s.len() {
            let cycle = (s[start].t_s / period_s).floor();
            let end = s[start..]
                .iter()
                .position(|p| (p.t_s / period_s).floor() != cycle)
                .map_or(s.len(), |k| start + k);
            // whole cycles only
            if end < s.len() && s[start].t_s - cycle * period_s < 0.01 {
                let (lo, hi) = s[start..end]
                    .iter()
                    .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                        (lo.min(p.jitter.heave_m), hi.max(p.jitter.heave_m))
                    });
                halves.push(0.5 * (hi - lo));
            }
            start = end;
        }
        halves.sort_by(f32::total_cmp);
        // whole cycles from t = 0 (a partial one would leak other frequencies)
        let cycles = (s.last().map_or(0.0, |p| p.t_s) / period_s).floor();
        let whole: Vec<&&PoseSample> = s.iter().filter(|p| p.t_s < cycles * period_s).collect();
        let at = |f: &dyn Fn(&PoseSample) -> f64, hz: f64| {
            let v: Vec<(f64, f64)> = whole.iter().map(|p| (p.t_s, f(p))).collect();
            amplitude_at(&v, hz)
        };
        let f = gait_hz as f64;
        BodyMotion {
            roll_at_f_deg: at(&|p| p.jitter.roll_rad.to_degrees() as f64, f),
            yaw_at_f_deg: at(&|p| p.jitter.yaw_rad.to_degrees() as f64, f),
            pitch_at_2f_deg: at(&|p| p.jitter.pitch_rad.to_degrees() as f64, 2.0 * f),
            heave_at_2f_m: at(&|p| p.jitter.heave_m as f64, 2.0 * f),
            roll_mean_deg,
            pitch_mean_deg,
            heave_mean_m,
            roll_rms_deg,
            pitch_rms_deg,
            yaw_rms_deg,
            heave_rms_m,
            heave_amplitude_m: halves.get(halves.len() / 2).copied().unwrap_or(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jitter::JitterOffsets;
    use glam::{Quat, Vec3};

    fn sample(t_s: f64, j: JitterOffsets) -> PoseSample {
        PoseSample {
            t_s,
            position_m: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            nominal_position_m: Vec3::ZERO,
            nominal_rotation: Quat::IDENTITY,
            base_height_m: 0.31,
            jitter: j,
            foot_contacts: [true; 4],
            joints_rad: [[0.0; 3]; 4],
            stand_up: false,
        }
    }

    /// `n` samples at 1 kHz of the jitter `at(w)`, w = 2 pi f t.
    fn trace_of(n: usize, f: f64, at: impl Fn(f64) -> JitterOffsets) -> Vec<PoseSample> {
        (0..n)
            .map(|k| {
                let t = k as f64 / 1000.0;
                sample(t, at(std::f64::consts::TAU * f * t))
            })
            .collect()
    }

    #[test]
    fn a_sinusoid_has_rms_a_over_root_two_and_its_amplitude() {
        // roll 2 deg at f = 2 Hz, heave 1 cm at 2f, sampled at 1 kHz for 10 s
        let f = 2.0f64;
        let trace = trace_of(10_000, f, |w| JitterOffsets {
            roll_rad: (2.0f64.to_radians() * w.sin()) as f32,
            heave_m: (0.01 * (2.0 * w).sin() + 0.002) as f32,
            ..Default::default()
        });
        let m = BodyMotion::of(&trace, f as f32);
        assert!(
            (m.roll_rms_deg - 2.0 / 2f32.sqrt()).abs() < 1e-3,
            "{}",
            m.roll_rms_deg
        );
        assert!(
            (m.heave_amplitude_m - 0.01).abs() < 1e-5,
            "{}",
            m.heave_amplitude_m
        );
        assert!((m.heave_mean_m - 0.002).abs() < 1e-5);
        assert!(m.pitch_rms_deg.abs() < 1e-6);
        // the components at f and 2f: roll's 2 deg at f, heave's 1 cm at 2f,
        // nothing of either at the other frequency
        assert!((m.roll_at_f_deg - 2.0).abs() < 1e-3, "{m:?}");
        assert!((m.heave_at_2f_m - 0.01).abs() < 1e-5, "{m:?}");
        assert!(m.pitch_at_2f_deg < 1e-6 && m.yaw_at_f_deg < 1e-6, "{m:?}");
    }

    #[test]
    fn a_slow_sway_and_the_other_frequency_are_not_the_gaits() {
        // roll: 3 deg at f / 5 plus 0.5 deg at f; pitch 1 deg at f (not 2f)
        let f = 2.3f64;
        let trace = trace_of(40_000, f, |w| JitterOffsets {
            roll_rad: (3f64.to_radians() * (w / 5.0).sin() + 0.5f64.to_radians() * (w + 0.3).sin())
                as f32,
            pitch_rad: (1f64.to_radians() * w.cos()) as f32,
            ..Default::default()
        });
        let m = BodyMotion::of(&trace, f as f32);
        // over whole cycles a slow component leaks a little (its period is
        // not a whole number of them): within 0.05 deg
        assert!((m.roll_at_f_deg - 0.5).abs() < 0.05, "{m:?}");
        assert!(m.roll_rms_deg > 2.0, "the RMS holds the slow sway: {m:?}");
        assert!(m.pitch_at_2f_deg < 0.01, "{m:?}");
    }
}
