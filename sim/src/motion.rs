//! Body-motion statistics of a pose trace: the figures RIG.md's plausible trot
//! bands are stated in (RMS of roll / pitch / yaw, amplitude of the heave).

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
        BodyMotion {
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

    #[test]
    fn a_sinusoid_has_rms_a_over_root_two_and_its_amplitude() {
        // roll 2 deg at f = 2 Hz, heave 1 cm at 2f, sampled at 1 kHz for 10 s
        let f = 2.0f64;
        let trace: Vec<PoseSample> = (0..10_000)
            .map(|k| {
                let t = k as f64 / 1000.0;
                let w = std::f64::consts::TAU * f * t;
                sample(
                    t,
                    JitterOffsets {
                        roll_rad: (2.0f64.to_radians() * w.sin()) as f32,
                        heave_m: (0.01 * (2.0 * w).sin() + 0.002) as f32,
                        ..Default::default()
                    },
                )
            })
            .collect();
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
    }
}
