//! IMU samples from the pose trace: gyro (body angular velocity) and
//! accelerometer (specific force in the base frame), with a per-sequence
//! turn-on bias and white noise.

use glam::{Quat, Vec3};
use kennel_scenes::rng::hash_normal;

/// Standard gravity (m/s^2).
pub const GRAVITY_MPS2: f32 = 9.80665;
/// Gyro white noise, 1 sigma (rad/s): a consumer MEMS IMU (estimate).
pub const GYRO_NOISE_RADPS: f32 = 0.002;
/// Accelerometer white noise, 1 sigma (m/s^2) (estimate).
pub const ACCEL_NOISE_MPS2: f32 = 0.02;
/// Turn-on biases, 1 sigma per axis, constant over a sequence (estimates for a
/// consumer MEMS IMU: about 0.2 deg/s and 3 mg).
pub const GYRO_BIAS_RADPS: f32 = 0.003;
pub const ACCEL_BIAS_MPS2: f32 = 0.03;

/// The seeded (gyro, accelerometer) turn-on biases of a sequence.
pub fn biases(seed: u64) -> (Vec3, Vec3) {
    let b = |c: u64, s: f32| hash_normal(seed.wrapping_mul(31).wrapping_add(1000 + c)) * s;
    (
        Vec3::new(
            b(1, GYRO_BIAS_RADPS),
            b(2, GYRO_BIAS_RADPS),
            b(3, GYRO_BIAS_RADPS),
        ),
        Vec3::new(
            b(4, ACCEL_BIAS_MPS2),
            b(5, ACCEL_BIAS_MPS2),
            b(6, ACCEL_BIAS_MPS2),
        ),
    )
}

/// One IMU reading in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    pub t_s: f64,
    pub gyro_radps: Vec3,
    pub accel_mps2: Vec3,
}

/// IMU readings from uniformly sampled poses (central differences; `seed` for the noise).
/// `breaks[k]` marks a sample the motion is not continuous into from the
/// one before (a stand-up reset): no difference spans it, the samples
/// beside it take one-sided ones as at the trace's ends.
pub fn imu_from_poses(
    t_s: &[f64],
    pos_m: &[Vec3],
    rot: &[Quat],
    breaks: &[bool],
    seed: u64,
) -> Vec<ImuSample> {
    let n = t_s.len();
    assert_eq!(breaks.len(), n, "one break flag per pose");
    let (gyro_bias, accel_bias) = biases(seed);
    let mut out = Vec::with_capacity(n);
    // the continuous stretch [first, last] that sample k lies in
    let mut lasts = vec![n.saturating_sub(1); n];
    for k in (0..n.saturating_sub(1)).rev() {
        lasts[k] = if breaks[k + 1] { k } else { lasts[k + 1] };
    }
    let mut first = 0;
    for k in 0..n {
        if breaks[k] {
            first = k;
        }
        let last = lasts[k];
        let (a, b) = (k.saturating_sub(1).max(first), (k + 1).min(last));
        let dt = (t_s[b] - t_s[a]) as f32;
        let gyro = if dt > 0.0 {
            // q and -q are one rotation: the short way round
            let dq = rot[a].conjugate() * rot[b];
            let dq = if dq.w < 0.0 { -dq } else { dq };
            let (axis, angle) = dq.to_axis_angle();
            // body-frame rate, expressed in the frame of sample k (differences are tiny)
            axis * angle / dt
        } else {
            Vec3::ZERO
        };
        // the second difference around k; at the trace's two ends around
        // the nearest inner sample (a one-sample-old acceleration, not a
        // jump to free fall's zero)
        let accel_world = if last - first >= 2 {
            let c = k.clamp(first + 1, last - 1);
            let h = ((t_s[c + 1] - t_s[c - 1]) * 0.5) as f32;
            (pos_m[c + 1] - 2.0 * pos_m[c] + pos_m[c - 1]) / (h * h)
        } else {
            Vec3::ZERO
        };
        let specific_world = accel_world + Vec3::Z * GRAVITY_MPS2;
        let accel = rot[k].conjugate() * specific_world;
        let key = seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let noise = |c: u64, s: f32| hash_normal(key.wrapping_add(c)) * s;
        out.push(ImuSample {
            t_s: t_s[k],
            gyro_radps: gyro
                + gyro_bias
                + Vec3::new(
                    noise(1, GYRO_NOISE_RADPS),
                    noise(2, GYRO_NOISE_RADPS),
                    noise(3, GYRO_NOISE_RADPS),
                ),
            accel_mps2: accel
                + accel_bias
                + Vec3::new(
                    noise(4, ACCEL_NOISE_MPS2),
                    noise(5, ACCEL_NOISE_MPS2),
                    noise(6, ACCEL_NOISE_MPS2),
                ),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_rest_the_accelerometer_reads_gravity_and_the_gyro_zero() {
        let t: Vec<f64> = (0..400).map(|k| k as f64 / 200.0).collect();
        let p = vec![Vec3::new(1.0, 2.0, 0.3); 400];
        let r = vec![Quat::IDENTITY; 400];
        let imu = imu_from_poses(&t, &p, &r, &vec![false; t.len()], 1);
        let (gb, ab) = biases(1);
        let mean_z: f32 = imu[1..399].iter().map(|s| s.accel_mps2.z).sum::<f32>() / 398.0;
        // noise 0.02 / sqrt(398) = 0.001
        assert!((mean_z - GRAVITY_MPS2 - ab.z).abs() < 0.005, "{mean_z}");
        let mean_gx: f32 = imu.iter().map(|s| s.gyro_radps.x).sum::<f32>() / 400.0;
        assert!((mean_gx - gb.x).abs() < 0.0005);
    }

    #[test]
    fn a_constant_acceleration_is_read_at_every_sample_ends_included() {
        // p = a t^2 / 2 with a = (1.5, -0.5, 2) m/s^2; second differences
        // are exact for a quadratic up to float rounding
        let a = Vec3::new(1.5, -0.5, 2.0);
        let t: Vec<f64> = (0..200).map(|k| k as f64 / 200.0).collect();
        let p: Vec<Vec3> = t.iter().map(|&t| a * (0.5 * (t * t) as f32)).collect();
        let r = vec![Quat::IDENTITY; 200];
        let imu = imu_from_poses(&t, &p, &r, &vec![false; t.len()], 2);
        let (_, ab) = biases(2);
        let want = a + Vec3::Z * GRAVITY_MPS2 + ab;
        // noise 0.02 per axis: 5 sigma, and float rounding of the positions
        // (about 1e-7 m over h^2 = 2.5e-5 s^2) below 0.02
        for s in [&imu[0], &imu[1], &imu[100], &imu[198], &imu[199]] {
            assert!(
                (s.accel_mps2 - want).abs().max_element() < 0.12,
                "{} {}",
                s.t_s,
                s.accel_mps2
            );
        }
    }

    #[test]
    fn no_difference_spans_a_stand_up_reset() {
        // a constant acceleration, then at sample 100 the body is set back
        // 0.5 m and turned 0.7 rad (a reset): every sample still reads the
        // acceleration and no turn, where differences across the jump
        // would read thousands of m/s^2 and 70 rad/s
        let a = Vec3::new(1.5, -0.5, 2.0);
        let t: Vec<f64> = (0..200).map(|k| k as f64 / 200.0).collect();
        let p: Vec<Vec3> = t
            .iter()
            .enumerate()
            .map(|(k, &t)| a * (0.5 * (t * t) as f32) - Vec3::X * if k >= 100 { 0.5 } else { 0.0 })
            .collect();
        let r: Vec<Quat> = (0..200)
            .map(|k| Quat::from_rotation_y(if k >= 100 { 0.7 } else { 0.0 }))
            .collect();
        let breaks: Vec<bool> = (0..200).map(|k| k == 100).collect();
        let imu = imu_from_poses(&t, &p, &r, &breaks, 2);
        let (gb, ab) = biases(2);
        for (k, s) in imu.iter().enumerate() {
            let want = r[k].conjugate() * (a + Vec3::Z * GRAVITY_MPS2) + ab;
            assert!(
                (s.accel_mps2 - want).abs().max_element() < 0.12,
                "{k}: {}",
                s.accel_mps2
            );
            assert!(
                (s.gyro_radps - gb).abs().max_element() < 0.012,
                "{k}: {}",
                s.gyro_radps
            );
        }
        // the same trace read without the break jumps at the reset
        let unbroken = imu_from_poses(&t, &p, &r, &[false; 200], 2);
        assert!(unbroken[100].gyro_radps.length() > 50.0);
        assert!(unbroken[99].accel_mps2.length() > 1000.0);
    }

    /// `n` samples at 200 Hz of a body turning at 0.5 rad/s about z in place.
    fn yawing(n: usize) -> (Vec<f64>, Vec<Vec3>, Vec<Quat>) {
        let t: Vec<f64> = (0..n).map(|k| k as f64 / 200.0).collect();
        let r = t
            .iter()
            .map(|&t| Quat::from_rotation_z(0.5 * t as f32))
            .collect();
        (t, vec![Vec3::ZERO; n], r)
    }

    #[test]
    fn constant_yaw_rate_is_measured() {
        let (t, p, r) = yawing(200);
        let imu = imu_from_poses(&t, &p, &r, &vec![false; t.len()], 2);
        let mean: f32 = imu.iter().map(|s| s.gyro_radps.z).sum::<f32>() / 200.0;
        assert!((mean - 0.5 - biases(2).0.z).abs() < 0.001, "{mean}");
    }

    #[test]
    fn a_pitched_body_reads_the_yaw_rate_in_its_own_frame() {
        // yawing at 0.5 rad/s about world z with the body pitched 0.5 rad
        // (world_from_body = Rz(0.5 t) Ry(0.5)): the body frame sees the
        // world's z as (-sin 0.5, 0, cos 0.5); a world-frame gyro would read
        // (0, 0, 0.5)
        let (t, p, r) = yawing(200);
        let pitched: Vec<Quat> = r.iter().map(|q| *q * Quat::from_rotation_y(0.5)).collect();
        let imu = imu_from_poses(&t, &p, &pitched, &vec![false; t.len()], 2);
        let n = imu.len() as f32;
        let mean = imu.iter().map(|s| s.gyro_radps).sum::<Vec3>() / n - biases(2).0;
        let want = Vec3::new(-0.5 * 0.5f32.sin(), 0.0, 0.5 * 0.5f32.cos());
        assert!((mean - want).length() < 0.002, "{mean} vs {want}");
    }

    #[test]
    fn a_quaternions_sign_does_not_change_the_rate() {
        // q and -q are one attitude: every other sample negated reads the same
        let (t, p, r) = yawing(50);
        let flipped: Vec<Quat> = r
            .iter()
            .enumerate()
            .map(|(k, &q)| if k % 2 == 1 { -q } else { q })
            .collect();
        let (a, b) = (
            imu_from_poses(&t, &p, &r, &vec![false; t.len()], 2),
            imu_from_poses(&t, &p, &flipped, &vec![false; t.len()], 2),
        );
        for (x, y) in a.iter().zip(&b) {
            assert!((x.gyro_radps - y.gyro_radps).length() < 1e-4, "{x:?} {y:?}");
        }
    }

    #[test]
    fn biases_are_seeded_and_of_their_stated_size() {
        assert_eq!(biases(5), biases(5));
        assert_ne!(biases(5), biases(6));
        // over many sequences the spread matches the stated sigma (within 10 %)
        let n = 4000;
        let var: f32 = (0..n).map(|s| biases(s).0.x.powi(2)).sum::<f32>() / n as f32;
        assert!(
            (var.sqrt() / GYRO_BIAS_RADPS - 1.0).abs() < 0.1,
            "{}",
            var.sqrt()
        );
    }
}
