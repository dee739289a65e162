//! The Unitree Go2 as rapier bodies: trunk plus four legs of three revolute joints.
//!
//! Numbers from RIG.md (the Go2's published URDF values): masses, the base
//! inertia, link lengths, joint and torque limits. The legs' link centres of
//! mass and inertias are not in RIG.md; they are rough estimates of slender
//! links (stated beside each value). Leg order FR, FL, RR, RL throughout.

use glam::{Mat3, Quat, Vec3};
use rapier3d::prelude::*;

/// Base (trunk) mass (kg) and its centre of mass in the base frame (m).
pub const BASE_MASS_KG: f32 = 6.921;
pub const BASE_COM_M: Vec3 = Vec3::new(0.0211, 0.0, -0.0054);
/// Diagonal base inertia about x, y, z (kg m^2): RIG.md lists the three
/// values without axes; the Go2's URDF has ixx 0.02448, iyy 0.098077,
/// izz 0.107, as a 0.376 x 0.094 x 0.114 m trunk has its least inertia
/// about its long axis x.
pub const BASE_INERTIA: Vec3 = Vec3::new(0.0245, 0.0981, 0.1070);
/// Base collision box half extents (m): 0.376 x 0.094 x 0.114.
pub const BASE_HALF_EXTENTS_M: Vec3 = Vec3::new(0.188, 0.047, 0.057);
/// Link masses (kg).
pub const HIP_MASS_KG: f32 = 0.678;
pub const THIGH_MASS_KG: f32 = 1.152;
pub const CALF_MASS_KG: f32 = 0.241;
/// Hip (abduction) joint offsets from the base origin (m), x forward, y left.
pub const HIP_X_M: f32 = 0.1934;
pub const HIP_Y_M: f32 = 0.0465;
/// Lateral offset of the thigh joint from the hip joint (m).
pub const THIGH_OFFSET_Y_M: f32 = 0.0955;
/// Thigh and calf lengths (m) and the foot sphere radius (m).
pub const THIGH_M: f32 = 0.213;
pub const CALF_M: f32 = 0.213;
pub const FOOT_RADIUS_M: f32 = 0.022;
/// Joint limits (rad).
pub const ABDUCTION_LIMIT_RAD: [f32; 2] = [-1.047, 1.047];
pub const FRONT_HIP_LIMIT_RAD: [f32; 2] = [-1.571, 3.491];
pub const REAR_HIP_LIMIT_RAD: [f32; 2] = [-0.524, 4.538];
pub const KNEE_LIMIT_RAD: [f32; 2] = [-2.723, -0.838];
/// Torque limits (N m): hip and thigh, knee.
pub const HIP_TORQUE_NM: f32 = 23.7;
pub const KNEE_TORQUE_NM: f32 = 45.43;
/// Total mass (kg), about 15.2 per RIG.md.
pub const TOTAL_MASS_KG: f32 = BASE_MASS_KG + 4.0 * (HIP_MASS_KG + THIGH_MASS_KG + CALF_MASS_KG);

/// Leg names in order.
pub const LEG_NAMES: [&str; 4] = ["FR", "FL", "RR", "RL"];

/// (x sign, y sign) of a leg: front +x, left +y.
pub fn leg_signs(leg: usize) -> (f32, f32) {
    match leg {
        0 => (1.0, -1.0),
        1 => (1.0, 1.0),
        2 => (-1.0, -1.0),
        _ => (-1.0, 1.0),
    }
}

/// The abduction joint's position in the base frame (m).
pub fn hip_in_base_m(leg: usize) -> Vec3 {
    let (sx, sy) = leg_signs(leg);
    Vec3::new(sx * HIP_X_M, sy * HIP_Y_M, 0.0)
}

/// Joint limits of joint `j` (0 abduction, 1 hip, 2 knee) of `leg`.
pub fn joint_limits_rad(leg: usize, j: usize) -> [f32; 2] {
    match (j, leg < 2) {
        (0, _) => ABDUCTION_LIMIT_RAD,
        (1, true) => FRONT_HIP_LIMIT_RAD,
        (1, false) => REAR_HIP_LIMIT_RAD,
        _ => KNEE_LIMIT_RAD,
    }
}

/// Torque limit of joint `j` (N m).
pub fn torque_limit_nm(j: usize) -> f32 {
    if j == 2 {
        KNEE_TORQUE_NM
    } else {
        HIP_TORQUE_NM
    }
}

/// Collision groups: the robot touches the ground only (no self-contacts).
pub const ROBOT_GROUP: Group = Group::GROUP_1;
pub const GROUND_GROUP: Group = Group::GROUP_2;

/// Handles of the robot's bodies and joints in a rapier world.
#[derive(Clone, Debug)]
pub struct Go2Handles {
    pub base: RigidBodyHandle,
    /// Per leg: the hip, thigh and calf bodies.
    pub links: [[RigidBodyHandle; 3]; 4],
    /// Per leg: the abduction, hip and knee joints.
    pub joints: [[MultibodyJointHandle; 3]; 4],
}

/// Motor gains of the joints (N m / rad, N m s / rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    pub kp_nm_per_rad: f32,
    pub kd_nms_per_rad: f32,
}

/// The payload's own inertia about its centre (kg m^2): the sensor mast as
/// a uniform column 0.10 x 0.10 m wide and 0.30 m tall (an estimate: the
/// LiDAR at its foot, the cameras and the PAL up to 0.28 m above it),
/// m (b^2 + c^2) / 12 per axis, for 1 kg.
const PAYLOAD_INERTIA_PER_KG: Vec3 = Vec3::new(
    (0.10 * 0.10 + 0.30 * 0.30) / 12.0,
    (0.10 * 0.10 + 0.30 * 0.30) / 12.0,
    (0.10 * 0.10 + 0.10 * 0.10) / 12.0,
);

/// The trunk with its payload (`payload`: mass in kg, centre in the base
/// frame) as one body: its centre of mass (base frame), mass and inertia
/// tensor about that centre (base axes): the trunk's and the payload's own
/// inertias moved there by the parallel-axis theorem, m (|d|^2 E - d d^T)
/// for an offset d. The centres' x-y offsets of a few millimetres against
/// their 0.125 m of height give products of inertia up to a tenth of the
/// roll inertia (the principal axes tilt by a few degrees).
pub fn trunk_with_payload(payload: (f32, Vec3)) -> (Vec3, f32, Mat3) {
    let (payload_kg, payload_at_m) = payload;
    let mass = BASE_MASS_KG + payload_kg;
    let com = (BASE_COM_M * BASE_MASS_KG + payload_at_m * payload_kg) / mass;
    let shift = |m: f32, d: Vec3| {
        (Mat3::from_diagonal(Vec3::splat(d.length_squared()))
            - Mat3::from_cols(d * d.x, d * d.y, d * d.z))
            * m
    };
    let inertia = Mat3::from_diagonal(BASE_INERTIA)
        + shift(BASE_MASS_KG, BASE_COM_M - com)
        + Mat3::from_diagonal(PAYLOAD_INERTIA_PER_KG * payload_kg)
        + shift(payload_kg, payload_at_m - com);
    (com, mass, inertia)
}

/// Adds the Go2 to `world` with its base at `world_from_base`, legs at `q_rad`.
/// `payload_com_m` shifts the base's centre of mass (a payload offset).
pub fn build(
    world: &mut PhysicsWorld,
    world_from_base: (Vec3, Quat),
    q_rad: &[[f32; 3]; 4],
    gains: Gains,
    payload: (f32, Vec3),
) -> Go2Handles {
    let (p0, r0) = world_from_base;
    let groups = InteractionGroups::new(ROBOT_GROUP, GROUND_GROUP, InteractionTestMode::And);
    let (base_com, base_mass, base_inertia) = trunk_with_payload(payload);
    let base = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(p0, r0))
            .additional_mass_properties(MassProperties::with_inertia_matrix(
                base_com,
                base_mass,
                base_inertia,
            ))
            .can_sleep(false)
            .build(),
    );
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(
            BASE_HALF_EXTENTS_M.x,
            BASE_HALF_EXTENTS_M.y,
            BASE_HALF_EXTENTS_M.z,
        )
        .density(0.0)
        .friction(0.6)
        .collision_groups(groups)
        .build(),
        base,
        &mut world.bodies,
    );
    let mut links = [[base; 3]; 4];
    let mut joints = Vec::new();
    for leg in 0..4 {
        let (_, sy) = leg_signs(leg);
        // joint origins in the base frame at q = 0 (link frames are parallel to the base)
        let hip_at = hip_in_base_m(leg);
        let thigh_at = hip_at + Vec3::new(0.0, sy * THIGH_OFFSET_Y_M, 0.0);
        let knee_at = thigh_at + Vec3::new(0.0, 0.0, -THIGH_M);
        let origins = [hip_at, thigh_at, knee_at];
        let axes = [Vec3::X, Vec3::Y, Vec3::Y];
        // (mass, local centre of mass, principal inertia): estimates for slender links
        let bodies = [
            (
                HIP_MASS_KG,
                Vec3::new(0.0, sy * 0.03, 0.0),
                Vec3::splat(6e-4),
            ),
            (
                THIGH_MASS_KG,
                Vec3::new(0.0, 0.0, -0.03),
                Vec3::new(5.5e-3, 5.5e-3, 1.0e-3),
            ),
            (
                CALF_MASS_KG,
                Vec3::new(0.0, 0.0, -0.11),
                Vec3::new(1.5e-3, 1.5e-3, 5e-5),
            ),
        ];
        let mut parent = base;
        let mut parent_origin = Vec3::ZERO;
        // the pose of each link follows from the joint angles
        let mut rot = r0;
        let mut pos = p0;
        let mut prev_origin = Vec3::ZERO;
        for j in 0..3 {
            let step = origins[j] - prev_origin;
            pos += rot * step;
            rot *= Quat::from_axis_angle(axes[j], q_rad[leg][j]);
            prev_origin = origins[j];
            let (m, com, inertia) = bodies[j];
            let body = world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(Pose::from_parts(pos, rot))
                    .additional_mass_properties(MassProperties::new(com, m, inertia))
                    .can_sleep(false)
                    .build(),
            );
            if j == 2 {
                world.colliders.insert_with_parent(
                    ColliderBuilder::ball(FOOT_RADIUS_M)
                        .translation(Vec3::new(0.0, 0.0, -CALF_M))
                        .density(0.0)
                        .friction(1.0)
                        .restitution(0.0)
                        .collision_groups(groups)
                        .build(),
                    body,
                    &mut world.bodies,
                );
            }
            let joint = RevoluteJointBuilder::new(axes[j])
                .local_anchor1(origins[j] - parent_origin)
                .local_anchor2(Vec3::ZERO)
                .limits(joint_limits_rad(leg, j))
                .motor_model(MotorModel::ForceBased)
                .motor_position(q_rad[leg][j], gains.kp_nm_per_rad, gains.kd_nms_per_rad)
                .motor_max_force(torque_limit_nm(j))
                .contacts_enabled(false);
            let h = world
                .multibody_joints
                .insert(parent, body, joint, true)
                .expect("a tree of links");
            joints.push(h);
            links[leg][j] = body;
            parent = body;
            parent_origin = origins[j];
        }
    }
    let joints = [0, 1, 2, 3].map(|l| [joints[3 * l], joints[3 * l + 1], joints[3 * l + 2]]);
    Go2Handles {
        base,
        links,
        joints,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_payload_moves_the_centre_and_adds_its_inertia() {
        // no payload: the trunk's own numbers
        let (com, mass, inertia) = trunk_with_payload((0.0, Vec3::Z));
        assert_eq!(
            (com, mass, inertia),
            (BASE_COM_M, BASE_MASS_KG, Mat3::from_diagonal(BASE_INERTIA))
        );
        // the 1.5 kg mast 0.12 m above the base origin, worked by hand: the
        // centre (6.921 (0.0211, 0, -0.0054) + 1.5 (0, 0, 0.12)) / 8.421; roll
        // 0.0245 + 6.921 0.022337^2 + 1.5 (0.01 + 0.09) / 12 + 1.5 0.103063^2
        let (com, mass, inertia) = trunk_with_payload((1.5, Vec3::new(0.0, 0.0, 0.12)));
        assert!((mass - 8.421).abs() < 1e-5);
        assert!(
            (com - Vec3::new(0.017342, 0.0, 0.016937))
                .abs()
                .max_element()
                < 1e-5,
            "{com}"
        );
        let diagonal = Vec3::new(inertia.x_axis.x, inertia.y_axis.y, inertia.z_axis.z);
        let want = Vec3::new(0.056386, 0.130535, 0.110049);
        assert!((diagonal - want).abs().max_element() < 1e-5, "{inertia}");
        // the product of inertia of the centres' x and z offsets:
        // -(6.921 (0.003758) (-0.022337) + 1.5 (-0.017342) (0.103063)); no y offsets
        assert!((inertia.z_axis.x - 0.003262).abs() < 2e-6, "{inertia}");
        assert_eq!(inertia.z_axis.x, inertia.x_axis.z);
        assert_eq!((inertia.y_axis.x, inertia.z_axis.y), (0.0, 0.0));
        // the mast more than doubles the roll inertia, the axis the trot rocks
        assert!(diagonal.x > 2.0 * BASE_INERTIA.x);
    }
}
