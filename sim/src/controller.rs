//! The gait controller: foot placement, swing paths, leg inverse kinematics and
//! joint position targets, run at the physics rate.
//!
//! Each leg follows the gait schedule. A stance foot holds the world point where
//! it landed; a swing foot travels to the next footstep: under its hip on the
//! desired body pose at touchdown, half a stance length ahead, plus a Raibert
//! correction for the velocity error. Joint targets are the inverse kinematics
//! of those world points seen from the *desired* body pose, so the stance legs
//! push the real body towards it (the restoring force of a position-controlled
//! leg) while the support changes every half cycle make it bob, sway and pitch.

use crate::gait::{leg_phase, swing_point, Gait, LegPhase};
use crate::go2::{hip_in_base_m, leg_signs, FOOT_RADIUS_M, THIGH_OFFSET_Y_M};
use crate::ik::{foot_from_hip_m, joints_for_foot};
use crate::robot::RobotState;
use crate::terrain::Terrain;
use glam::{Quat, Vec3};

/// Swing height above the higher of lift-off and landing (m).
pub const SWING_CLEARANCE_M: f32 = 0.07;
/// Raibert gain on the velocity error (s).
pub const RAIBERT_GAIN_S: f32 = 0.12;
/// Bound on the stance sweep's joint rates (rad/s), near a straight leg.
pub const MAX_SWEEP_RATE_RADPS: f32 = 10.0;
/// Virtual body dampers (N s/m).
pub const VERTICAL_DAMPING_NS_PER_M: f32 = 40.0;
pub const HORIZONTAL_DAMPING_NS_PER_M: f32 = 150.0;
/// A swing foot that touches the ground after this fraction of its swing
/// starts its stance there; the contact gap that counts as touching (m).
pub const EARLY_TOUCHDOWN_U: f32 = 0.6;
pub const TOUCHDOWN_GAP_M: f32 = 0.002;
/// Steepest ground a foot is put down on (rise over run, about 27 degrees).
pub const MAX_FOOTHOLD_SLOPE: f32 = 0.5;
/// Largest foothold offset from under the hip, forward and sideways (m).
pub const MAX_STEP_FORE_M: f32 = 0.16;
pub const MAX_STEP_SIDE_M: f32 = 0.06;
/// Attitude feedback of the stance legs: the legs are commanded as if the body
/// should tilt past the nominal attitude by this multiple of its error, plus a
/// rate term (s); this stiffens roll and pitch beyond the joints' own springs.
pub const ATTITUDE_GAIN: f32 = 0.5;
pub const ATTITUDE_RATE_GAIN_S: f32 = 0.125;

/// A desired body pose and its velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyTarget {
    pub position_m: Vec3,
    pub rotation: Quat,
    pub linvel_mps: Vec3,
    pub yaw_rate_radps: f32,
    /// The rate of a sway on top of the yaw rate (rad/s, body frame): the
    /// stance legs' rate feedback follows it rather than damping it.
    pub sway_rate_radps: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum LegMemory {
    Standing,
    Stance { anchor_m: Vec3 },
    Swing { lift_m: Vec3 },
}

/// The controller's per-leg memory across steps.
#[derive(Clone, Debug)]
pub struct GaitController {
    pub gait: Gait,
    pub gait_hz: f32,
    /// The robot's weight (N) and the joints' position gain (N m/rad).
    pub weight_n: f32,
    pub kp_nm_per_rad: f32,
    pub kd_nms_per_rad: f32,
    /// Swing height above the higher of lift-off and landing (m).
    pub clearance_m: f32,
    legs: [LegMemory; 4],
}

/// Joint targets and the contact schedule of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegCommand {
    pub q_target_rad: [[f32; 3]; 4],
    /// True for legs the schedule has on the ground.
    pub stance: [bool; 4],
}

impl GaitController {
    pub fn new(
        gait: Gait,
        gait_hz: f32,
        weight_n: f32,
        kp_nm_per_rad: f32,
        kd_nms_per_rad: f32,
    ) -> GaitController {
        GaitController {
            gait,
            gait_hz,
            weight_n,
            kp_nm_per_rad,
            kd_nms_per_rad,
            clearance_m: SWING_CLEARANCE_M,
            legs: [LegMemory::Standing; 4],
        }
    }

    /// Joint targets at gait phase `cycle` (None: stand on all four feet).
    /// `target_at(dt)` gives the desired body `dt` seconds ahead (for footholds).
    pub fn command(
        &mut self,
        cycle: Option<f64>,
        state: &RobotState,
        target: &BodyTarget,
        target_at: &dyn Fn(f32) -> BodyTarget,
        terrain: &Terrain,
    ) -> LegCommand {
        let period_s = 1.0 / self.gait_hz;
        let stance_s = period_s * self.gait.duty();
        let swing_s = period_s - stance_s;
        let mut q_target_rad = [[0.0; 3]; 4];
        let mut stance = [true; 4];
        // stance legs: the desired body with attitude feedback; swing legs: the
        // measured body, so swing feet reach their world targets
        let err = rotation_error(target.rotation, state.rotation);
        let rate_err = state.rotation.inverse() * state.angvel_radps
            - target.rotation.inverse() * (Vec3::Z * target.yaw_rate_radps)
            - target.sway_rate_radps;
        let correction = -(err * ATTITUDE_GAIN + rate_err * ATTITUDE_RATE_GAIN_S);
        let stance_rot = target.rotation * Quat::from_scaled_axis(correction);
        let stance_frame = (stance_rot.inverse(), target.position_m);
        let swing_frame = (state.rotation.inverse(), state.position_m);
        for leg in 0..4 {
            let foot_now = state.feet_m[leg];
            let phase = cycle.map(|c| leg_phase(self.gait, leg, c));
            let foot_target_m = match (phase, self.legs[leg]) {
                (None, _) => {
                    self.legs[leg] = LegMemory::Standing;
                    foothold(target, leg, terrain, Vec3::ZERO)
                }
                (Some(LegPhase::Stance { .. }), LegMemory::Stance { anchor_m }) => anchor_m,
                (Some(LegPhase::Stance { .. }), _) => {
                    // touchdown: hold the point where the foot is, on the ground
                    let g = terrain.height_m(foot_now.x, foot_now.y) + FOOT_RADIUS_M;
                    let anchor_m = Vec3::new(foot_now.x, foot_now.y, g);
                    self.legs[leg] = LegMemory::Stance { anchor_m };
                    anchor_m
                }
                (Some(LegPhase::Swing { u }), LegMemory::Stance { anchor_m }) if u > 0.5 => {
                    // landed early (a bump, a tilted body): the foot stays down
                    anchor_m
                }
                (Some(LegPhase::Swing { u }), LegMemory::Swing { .. })
                    if u > EARLY_TOUCHDOWN_U
                        && foot_now.z
                            - terrain.height_m(foot_now.x, foot_now.y)
                            - FOOT_RADIUS_M
                            < TOUCHDOWN_GAP_M =>
                {
                    let g = terrain.height_m(foot_now.x, foot_now.y) + FOOT_RADIUS_M;
                    let anchor_m = Vec3::new(foot_now.x, foot_now.y, g);
                    self.legs[leg] = LegMemory::Stance { anchor_m };
                    anchor_m
                }
                (Some(LegPhase::Swing { u }), memory) => {
                    let lift_m = match memory {
                        LegMemory::Swing { lift_m } => lift_m,
                        _ => {
                            self.legs[leg] = LegMemory::Swing { lift_m: foot_now };
                            foot_now
                        }
                    };
                    stance[leg] = false;
                    // the footstep: under the hip of the desired body at touchdown,
                    // half a stance ahead, corrected by the velocity error
                    // the measured body carried to touchdown at its own velocity;
                    // the neutral point half a stance ahead; Raibert's correction
                    let remaining_s = (1.0 - u) * swing_s;
                    let ahead = target_at(remaining_s);
                    let v = Vec3::new(state.linvel_mps.x, state.linvel_mps.y, 0.0);
                    let yaw_ahead = BodyTarget {
                        position_m: state.position_m + v * remaining_s,
                        ..ahead
                    };
                    let dv = v - Vec3::new(target.linvel_mps.x, target.linvel_mps.y, 0.0);
                    let offset = v * (0.5 * stance_s) + dv * RAIBERT_GAIN_S;
                    // keep the step inside the leg's workspace: legs never cross
                    let (yaw, _, _) = ahead.rotation.to_euler(glam::EulerRot::ZYX);
                    let heading = Quat::from_rotation_z(yaw);
                    let local = heading.inverse() * offset;
                    let local = Vec3::new(
                        local.x.clamp(-MAX_STEP_FORE_M, MAX_STEP_FORE_M),
                        local.y.clamp(-MAX_STEP_SIDE_M, MAX_STEP_SIDE_M),
                        0.0,
                    );
                    let land_m = foothold(&yaw_ahead, leg, terrain, heading * local);
                    let top = obstacle_top(terrain, lift_m, land_m);
                    swing_point(lift_m, land_m, top, self.clearance_m, u)
                }
            };
            let frame = if stance[leg] {
                stance_frame
            } else {
                swing_frame
            };
            let in_base = frame.0 * (foot_target_m - frame.1);
            q_target_rad[leg] = joints_for_foot(leg, in_base - hip_in_base_m(leg));
        }
        // load feedforward: each stance leg carries its share of the weight, so
        // the joint springs are pre-loaded by tau = J^T f (f: the foot's push on
        // the ground, in the base frame) instead of sagging under it
        // plus a virtual damper on the body's velocity error (vertical and
        // horizontal), shared by the stance feet, so the support changes do not
        // pump the body into hops and the body keeps up with the target
        let n_stance = stance.iter().filter(|s| **s).count().max(1) as f32;
        let v_err = target.linvel_mps - state.linvel_mps;
        let body_force = Vec3::new(0.0, 0.0, self.weight_n)
            + Vec3::new(
                v_err.x * HORIZONTAL_DAMPING_NS_PER_M,
                v_err.y * HORIZONTAL_DAMPING_NS_PER_M,
                v_err.z * VERTICAL_DAMPING_NS_PER_M,
            );
        let push_world = -body_force / n_stance;
        for leg in 0..4 {
            if !stance[leg] {
                continue;
            }
            let push_base = state.rotation.inverse() * push_world;
            let q = q_target_rad[leg];
            let jac = leg_jacobian(leg, q);
            // the stance foot sweeps back under the moving body: the joint rates
            // that sweep implies, so the motors' damping does not brake the walk
            let foot_rate = -(target.rotation.inverse() * target.linvel_mps);
            let qdot = glam::Mat3::from_cols(jac[0], jac[1], jac[2])
                .inverse()
                .mul_vec3(foot_rate)
                .clamp(
                    Vec3::splat(-MAX_SWEEP_RATE_RADPS),
                    Vec3::splat(MAX_SWEEP_RATE_RADPS),
                );
            let qdot = if qdot.is_finite() { qdot } else { Vec3::ZERO };
            for j in 0..3 {
                let tau = jac[j].dot(push_base);
                q_target_rad[leg][j] += (tau + self.kd_nms_per_rad * qdot[j]) / self.kp_nm_per_rad;
            }
        }
        LegCommand {
            q_target_rad,
            stance,
        }
    }
}

/// Columns d(foot)/d(q_j) of the leg Jacobian (central differences).
fn leg_jacobian(leg: usize, q: [f32; 3]) -> [Vec3; 3] {
    let h = 1e-3;
    [0, 1, 2].map(|j| {
        let (mut a, mut b) = (q, q);
        a[j] += h;
        b[j] -= h;
        (foot_from_hip_m(leg, a) - foot_from_hip_m(leg, b)) / (2.0 * h)
    })
}

/// The foothold of `leg` under its thigh joint on the body pose `b`, shifted by
/// `offset_m` in the world, on the ground.
fn foothold(b: &BodyTarget, leg: usize, terrain: &Terrain, offset_m: Vec3) -> Vec3 {
    let (_, sy) = leg_signs(leg);
    let under = hip_in_base_m(leg) + Vec3::new(0.0, sy * THIGH_OFFSET_Y_M, 0.0);
    // the yaw-only frame keeps footholds level when the body pitches or rolls
    let (yaw, _, _) = b.rotation.to_euler(glam::EulerRot::ZYX);
    let p = b.position_m + Quat::from_rotation_z(yaw) * under + offset_m;
    let p = off_edges(terrain, glam::Vec2::new(p.x, p.y), yaw);
    Vec3::new(p.x, p.y, terrain.height_m(p.x, p.y) + FOOT_RADIUS_M)
}

/// A foothold near `p` that is not on a step's edge: when the ground there is
/// steeper than `MAX_FOOTHOLD_SLOPE`, the nearest flatter point along the
/// heading (up to 12 cm back or forth).
fn off_edges(terrain: &Terrain, p: glam::Vec2, yaw: f32) -> glam::Vec2 {
    let heading = glam::Vec2::new(yaw.cos(), yaw.sin());
    let slope = |q: glam::Vec2| {
        let h = FOOT_RADIUS_M;
        let dx = terrain.height_m(q.x + h, q.y) - terrain.height_m(q.x - h, q.y);
        let dy = terrain.height_m(q.x, q.y + h) - terrain.height_m(q.x, q.y - h);
        (dx * dx + dy * dy).sqrt() / (2.0 * h)
    };
    if slope(p) <= MAX_FOOTHOLD_SLOPE {
        return p;
    }
    for k in 1..=6 {
        for sign in [1.0, -1.0] {
            let q = p + heading * (sign * 0.02 * k as f32);
            if slope(q) <= MAX_FOOTHOLD_SLOPE {
                return q;
            }
        }
    }
    p
}

/// The highest ground (foot centre) along the straight line from `a` to `b`.
fn obstacle_top(terrain: &Terrain, a: Vec3, b: Vec3) -> f32 {
    let mut top = f32::MIN;
    for k in 0..=8 {
        let p = a.lerp(b, k as f32 / 8.0);
        top = top.max(terrain.height_m(p.x, p.y) + FOOT_RADIUS_M);
    }
    top
}

/// The rotation from `target` to `state` (in `target`'s frame) as a scaled
/// axis, the short way round: `q` and `-q` are one rotation, and the nominal
/// attitude's quaternion changes sign where its yaw wraps by a full turn
/// (at each end of a walk's there-and-back cycle), which read as an error
/// of a full turn and tipped the robot over.
pub(crate) fn rotation_error(target: Quat, state: Quat) -> Vec3 {
    let q = target.inverse() * state;
    if q.w < 0.0 { -q } else { q }.to_scaled_axis()
}
