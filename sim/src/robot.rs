//! The rapier world holding the ground and the Go2: stepping and reading state.

use crate::go2::{self, Gains, Go2Handles, CALF_M};
use crate::terrain::Terrain;
use glam::{Quat, Vec3};
use rapier3d::prelude::*;

/// The measured state of the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    /// world_from_base.
    pub position_m: Vec3,
    pub rotation: Quat,
    /// Base velocities in the world frame.
    pub linvel_mps: Vec3,
    pub angvel_radps: Vec3,
    /// Joint angles per leg (abduction, hip, knee) (rad).
    pub q_rad: [[f32; 3]; 4],
    /// Foot sphere centres in the world (m).
    pub feet_m: [Vec3; 4],
}

/// The physics world of one episode.
pub struct Robot {
    world: PhysicsWorld,
    pub handles: Go2Handles,
    gains: Gains,
}

impl std::fmt::Debug for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Robot")
            .field("bodies", &self.world.bodies.len())
            .field("gains", &self.gains)
            .finish()
    }
}

impl Robot {
    /// A world with `terrain` and the Go2 at `world_from_base`, joints at
    /// `q_rad`, every body moving at `linvel_mps`.
    pub fn new(
        terrain: &Terrain,
        world_from_base: (Vec3, Quat),
        q_rad: &[[f32; 3]; 4],
        linvel_mps: Vec3,
        gains: Gains,
        payload: (f32, Vec3),
        dt_s: f32,
    ) -> Robot {
        let mut world = PhysicsWorld::new();
        world.gravity = Vec3::new(0.0, 0.0, -crate::imu::GRAVITY_MPS2);
        world.integration_parameters.dt = dt_s;
        let ground = world.bodies.insert(RigidBodyBuilder::fixed().build());
        world
            .colliders
            .insert_with_parent(terrain.collider(), ground, &mut world.bodies);
        let handles = go2::build(&mut world, world_from_base, q_rad, gains, payload);
        // the multibody keeps its own joint coordinates (zero when built): set
        // them, then let its forward kinematics place the link bodies
        let links: Vec<(usize, f32)> = (0..12)
            .filter_map(|k| {
                let (leg, j) = (k / 3, k % 3);
                world
                    .multibody_joints
                    .get(handles.joints[leg][j])
                    .and_then(|(mb, id)| mb.link(id).map(|l| (l.assembly_id(), q_rad[leg][j])))
            })
            .collect();
        if let Some((mb, _)) = world.multibody_joints.get_mut(handles.joints[0][0]) {
            let mut disp = vec![0.0; mb.ndofs()];
            for (at, q) in links {
                disp[at] = q;
            }
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
            let mut v = mb.generalized_velocity_mut();
            for a in 0..3 {
                v[a] = linvel_mps[a];
            }
        }
        Robot {
            world,
            handles,
            gains,
        }
    }

    /// Sets the joints' target angles (rad) for the next step: each motor
    /// applies kp (q* - q) - kd qdot, within its torque limit.
    pub fn set_targets(&mut self, q_target_rad: &[[f32; 3]; 4]) {
        for leg in 0..4 {
            for j in 0..3 {
                let h = self.handles.joints[leg][j];
                if let Some((mb, id)) = self.world.multibody_joints.get_mut(h) {
                    if let Some(link) = mb.link_mut(id) {
                        link.joint.data.set_motor_position(
                            JointAxis::AngX,
                            q_target_rad[leg][j],
                            self.gains.kp_nm_per_rad,
                            self.gains.kd_nms_per_rad,
                        );
                    }
                }
            }
        }
    }

    /// Applies a wrench (world frame, about the base origin) to the base for the next step.
    pub fn push_base(&mut self, force_n: Vec3, torque_nm: Vec3) {
        let b = &mut self.world.bodies[self.handles.base];
        b.reset_forces(false);
        b.reset_torques(false);
        b.add_force(force_n, true);
        b.add_torque(torque_nm, true);
    }

    /// Advances the world by one step.
    pub fn step(&mut self) {
        self.world.step();
    }

    /// The measured state.
    pub fn state(&self) -> RobotState {
        let bodies = &self.world.bodies;
        let base = &bodies[self.handles.base];
        let mut q_rad = [[0.0; 3]; 4];
        let mut feet_m = [Vec3::ZERO; 4];
        let axes = [Vec3::X, Vec3::Y, Vec3::Y];
        for leg in 0..4 {
            let mut parent = *base.rotation();
            for j in 0..3 {
                let link = &bodies[self.handles.links[leg][j]];
                let rel = parent.inverse() * *link.rotation();
                q_rad[leg][j] = twist_angle(rel, axes[j]);
                parent = *link.rotation();
            }
            let calf = &bodies[self.handles.links[leg][2]];
            feet_m[leg] = calf
                .position()
                .transform_point(Vec3::new(0.0, 0.0, -CALF_M));
        }
        RobotState {
            position_m: base.translation(),
            rotation: *base.rotation(),
            linvel_mps: base.linvel(),
            angvel_radps: base.angvel(),
            q_rad,
            feet_m,
        }
    }
}

/// The angle of the rotation `q` about the unit `axis` (its twist component).
fn twist_angle(q: Quat, axis: Vec3) -> f32 {
    let v = Vec3::new(q.x, q.y, q.z).dot(axis);
    let a = 2.0 * v.atan2(q.w);
    // wrap to (-pi, pi]
    (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::foot_from_hip_m;

    #[test]
    fn stands_on_flat_ground_with_motors_holding_the_pose() {
        let terrain = Terrain::flat(0.0, 2.0);
        let q = [[0.0, 0.8, -1.5]; 4];
        let h = -foot_from_hip_m(0, q[0]).z + crate::go2::FOOT_RADIUS_M;
        let gains = Gains {
            kp_nm_per_rad: 150.0,
            kd_nms_per_rad: 10.0,
        };
        let mut r = Robot::new(
            &terrain,
            (Vec3::new(0.0, 0.0, h), Quat::IDENTITY),
            &q,
            Vec3::ZERO,
            gains,
            (0.0, Vec3::ZERO),
            0.005,
        );
        // the multibody starts at the joint angles it was given, feet on the ground
        let s0 = r.state();
        for leg in 0..4 {
            for j in 0..3 {
                assert!(
                    (s0.q_rad[leg][j] - q[leg][j]).abs() < 1e-4,
                    "{:?}",
                    s0.q_rad
                );
            }
            assert!((s0.feet_m[leg].z - crate::go2::FOOT_RADIUS_M).abs() < 1e-4);
        }
        for _ in 0..400 {
            r.set_targets(&q);
            r.step();
        }
        // 2 s later it still stands: the legs sag by the load over kp (measured 8 mm)
        let s = r.state();
        assert!(
            (s.position_m.z - h).abs() < 0.015,
            "z {} vs {h}",
            s.position_m.z
        );
        // with fixed targets (no load feed-forward) the front legs, under the
        // base's forward centre of mass, sag more: measured 0.035 rad nose
        // down, 0.010 roll (the tilt of the body's up axis; the creeping feet
        // also turn it 0.05 rad in yaw, which is no tilt)
        let tilt = (s.rotation * Vec3::Z).angle_between(Vec3::Z);
        assert!(tilt < 0.04, "tilt {tilt} rad");
        // rapier lets loaded feet creep: measured 6.4 cm forward in 2 s with
        // fixed targets (the walking controller re-anchors its feet every step
        // and tracks the nominal path, so it does not accumulate there)
        let slid = s.position_m.truncate().length();
        assert!(slid < 0.1, "it slid {slid} m");
    }
}
