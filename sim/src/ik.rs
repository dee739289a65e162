//! Leg kinematics of the Go2: forward and closed-form inverse kinematics.
//!
//! Frames: the foot (sphere centre) relative to the leg's abduction joint, in
//! the base frame. Joints: abduction q0 about x, hip q1 about y, knee q2 about
//! y; at q = 0 the leg hangs straight down; the knee bends backward (q2 < 0).

use crate::go2::{leg_signs, CALF_M, THIGH_M, THIGH_OFFSET_Y_M};
use glam::Vec3;

/// The foot relative to the abduction joint for joint angles `q` (rad).
pub fn foot_from_hip_m(leg: usize, q: [f32; 3]) -> Vec3 {
    let d = leg_signs(leg).1 * THIGH_OFFSET_Y_M;
    let (s1, c1) = q[1].sin_cos();
    let (s12, c12) = (q[1] + q[2]).sin_cos();
    // in the abducted leg plane: x forward, h down
    let x = -THIGH_M * s1 - CALF_M * s12;
    let h = THIGH_M * c1 + CALF_M * c12;
    let (s0, c0) = q[0].sin_cos();
    Vec3::new(x, d * c0 + h * s0, d * s0 - h * c0)
}

/// Joint angles (rad) that put the foot at `p` relative to the abduction joint;
/// a point out of reach is pulled onto the workspace boundary (the leg
/// straightens towards it) so the result is always finite.
pub fn joints_for_foot(leg: usize, p: Vec3) -> [f32; 3] {
    let d = leg_signs(leg).1 * THIGH_OFFSET_Y_M;
    let r2_yz = p.y * p.y + p.z * p.z;
    let h = (r2_yz - d * d).max(1e-6).sqrt();
    let denom = d * d + h * h;
    let c0 = (d * p.y - h * p.z) / denom;
    let s0 = (h * p.y + d * p.z) / denom;
    let q0 = s0.atan2(c0);
    let reach_max = THIGH_M + CALF_M - 1e-4;
    let reach_min = 0.08;
    let r = (p.x * p.x + h * h).sqrt();
    let scale = r.clamp(reach_min, reach_max) / r.max(1e-6);
    let (x, h) = (p.x * scale, h * scale);
    let r2 = x * x + h * h;
    let c2 =
        ((r2 - THIGH_M * THIGH_M - CALF_M * CALF_M) / (2.0 * THIGH_M * CALF_M)).clamp(-1.0, 1.0);
    let q2 = -c2.acos();
    let q1 = (-x).atan2(h) - (CALF_M * q2.sin()).atan2(THIGH_M + CALF_M * q2.cos());
    [q0, q1, q2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn inverse_kinematics_inverts_forward_kinematics() {
        for leg in 0..4 {
            for &q in &[
                [0.0, 0.8, -1.5],
                [0.2, 0.5, -1.2],
                [-0.3, 1.1, -2.0],
                [0.1, -0.2, -0.9],
            ] {
                let p = foot_from_hip_m(leg, q);
                let back = joints_for_foot(leg, p);
                for j in 0..3 {
                    assert_abs_diff_eq!(back[j], q[j], epsilon = 1e-4);
                }
            }
        }
    }

    #[test]
    fn standing_pose_is_below_the_thigh_joint() {
        // q = (0, 0.8, -1.5): foot 1.6 cm behind the hip, 31.1 cm below it
        let p = foot_from_hip_m(1, [0.0, 0.8, -1.5]);
        let x = -0.213 * 0.8f32.sin() - 0.213 * (-0.7f32).sin();
        let h = 0.213 * 0.8f32.cos() + 0.213 * 0.7f32.cos();
        assert_abs_diff_eq!(p, Vec3::new(x, 0.0955, -h), epsilon = 1e-6);
        // a straight leg at q = 0 hangs 0.426 m below
        assert_abs_diff_eq!(
            foot_from_hip_m(0, [0.0; 3]),
            Vec3::new(0.0, -0.0955, -0.426),
            epsilon = 1e-6
        );
    }

    #[test]
    fn out_of_reach_targets_stay_finite() {
        let q = joints_for_foot(2, Vec3::new(0.0, 0.0, -2.0));
        assert!(q.iter().all(|v| v.is_finite()));
        let p = foot_from_hip_m(2, q);
        assert!(p.length() < 0.44);
    }
}
