//! The physics loop of an episode: the controller walks the rapier Go2 along
//! the nominal trajectory; the loop samples the pose trace, measures the
//! jitter and watches for falls.

use crate::controller::{BodyTarget, GaitController};
use crate::episode::{EpisodeConfig, PoseSample, SimError, LEAD_S, MAX_PHYSICS_DT_S, WARMUP_S};
use crate::go2::{hip_in_base_m, leg_signs, Gains, FOOT_RADIUS_M, THIGH_OFFSET_Y_M, TOTAL_MASS_KG};
use crate::ik::joints_for_foot;
use crate::jitter::{JitterOffsets, JitterSources, PAYLOAD_KG};
use crate::nominal::Nominal;
use crate::robot::{Robot, RobotState};
use crate::terrain::Terrain;
use glam::{EulerRot, Quat, Vec3};

/// Integral gain of the body height loop (1/s) and its bound (m): it takes
/// out the legs' static sag, not the gait's oscillation.
const POSITION_KI: f32 = 1.5;
const POSITION_BIAS_MAX_M: f32 = 0.03;
/// Integral gain (1/s) and bound (rad) of the slow roll / pitch loop: it
/// takes out steady leans (a payload's static tilt, a trot's lateral bias).
const TILT_KI: f32 = 1.0;
const TILT_BIAS_MAX_RAD: f32 = 0.09;
/// Natural frequency (Hz) and damping ratio of the virtual body stabiliser.
const STABILISER_HZ: f32 = 26.0;
const ROLL_RATE_FRACTION: f32 = 0.5;
const STABILISER_ZETA: f32 = 1.0;
/// The stabiliser's roll / pitch / yaw inertias (kg m^2), which scale its
/// gains. Roll's is kept low: the wrench is applied explicitly, once per 5 ms
/// step, and with the bare trunk's roll inertia of 0.0245 (its URDF value;
/// 0.056 with the mast) a larger roll damping overshoots every step and tips
/// the robot over.
const BODY_INERTIA: Vec3 = Vec3::new(0.05, 0.40, 0.45);
/// Fall bounds: base height above the ground (m) and attitude error (rad).
const HEIGHT_BOUNDS_M: [f32; 2] = [0.12, 0.55];
const ATTITUDE_BOUND_RAD: f32 = 0.7;
/// A foot counts as on the ground within this gap (m).
const CONTACT_GAP_M: f32 = 0.004;

pub(crate) struct Walker<'a> {
    pub config: &'a EpisodeConfig,
    pub sources: &'a JitterSources,
    pub terrain: &'a Terrain,
    pub nominal: &'a Nominal<'a>,
}

impl Walker<'_> {
    fn gains(&self) -> Gains {
        Gains {
            kp_nm_per_rad: self.config.kp_nm_per_rad,
            kd_nms_per_rad: self.config.kd_nms_per_rad,
        }
    }

    /// A robot standing on the nominal pose at `t_s`, moving with it.
    fn stand_up(&self, t_s: f64, dt_s: f32) -> Robot {
        let n = self.nominal.at(t_s);
        let (yaw, _, _) = n.rotation.to_euler(EulerRot::ZYX);
        let mut q = [[0.0; 3]; 4];
        for (leg, q_leg) in q.iter_mut().enumerate() {
            let under = hip_in_base_m(leg) + Vec3::Y * leg_signs(leg).1 * THIGH_OFFSET_Y_M;
            let mut foot_w = n.position_m + Quat::from_rotation_z(yaw) * under;
            foot_w.z = self.terrain.height_m(foot_w.x, foot_w.y) + FOOT_RADIUS_M;
            let in_base = n.rotation.inverse() * (foot_w - n.position_m);
            *q_leg = joints_for_foot(leg, in_base - hip_in_base_m(leg));
        }
        Robot::new(
            self.terrain,
            (n.position_m, n.rotation),
            &q,
            n.linvel_mps,
            self.gains(),
            self.sources.payload(),
            dt_s,
        )
    }

    /// Runs the episode: the trace at the configured rate and the reset times.
    pub fn run(&self) -> Result<(Vec<PoseSample>, Vec<f64>), SimError> {
        let c = self.config;
        let period_s = 1.0 / c.trace_rate_hz;
        let substeps = (period_s / MAX_PHYSICS_DT_S).ceil() as usize;
        let dt = period_s / substeps as f64;
        let t0 = -LEAD_S - WARMUP_S;
        let warm_steps = (WARMUP_S / dt).round() as usize;
        let samples = ((c.duration_s + LEAD_S) / period_s).round() as usize + 1;
        let total_steps = warm_steps + (samples - 1) * substeps;
        let mut robot = self.stand_up(t0, dt as f32);
        let mass = TOTAL_MASS_KG + PAYLOAD_KG;
        let make_controller = || {
            let mut g = GaitController::new(
                c.gait,
                c.gait_hz,
                mass * crate::imu::GRAVITY_MPS2,
                c.kp_nm_per_rad,
                c.kd_nms_per_rad,
            );
            g.clearance_m = self.sources.swing_clearance_m();
            g
        };
        let mut controller = make_controller();
        let mut bias_m = Vec3::ZERO;
        let mut tilt_bias = Vec3::ZERO;
        let mut trace = Vec::with_capacity(samples);
        let mut resets_s = Vec::new();
        // a reset since the last trace sample
        let mut stood_up = false;
        let w_stab = self.sources.stabiliser_weight();
        let omega = std::f32::consts::TAU * STABILISER_HZ;
        for step in 0..=total_steps {
            let t = t0 + step as f64 * dt;
            let mut state = robot.state();
            let n = self.nominal.at(t);
            if let Err(e) = self.check(t, &state, &n) {
                if !c.recover_falls {
                    return Err(e);
                }
                // the stand-up reset: the robot stands again on its nominal pose
                resets_s.push(t);
                stood_up = true;
                robot = self.stand_up(t, dt as f32);
                controller = make_controller();
                bias_m = Vec3::ZERO;
                tilt_bias = Vec3::ZERO;
                state = robot.state();
            }
            if step >= warm_steps && (step - warm_steps).is_multiple_of(substeps) {
                trace.push(PoseSample {
                    // (the first sample has none before it)
                    stand_up: std::mem::take(&mut stood_up) && !trace.is_empty(),
                    ..self.sample(t, &state, &n)
                });
            }
            if step == total_steps {
                break;
            }
            let cycle = c.gait_hz as f64 * (t - t0);
            // the warm-up eases from a stabilised start into the full sources
            let warm = (((t - t0) / (0.75 * WARMUP_S)) as f32).clamp(0.0, 1.0);
            // the trot's sway rides on the target (the footholds' `ahead`
            // does not carry it)
            let (sway_rad, sway_m) = self.sources.sway(cycle);
            let (sway_rate, sway_mps) = self.sources.sway_rate(cycle, c.gait_hz);
            let sway = warm * crate::jitter::sway_weight(c.gait, c.speed_mps);
            let (sway_rad, sway_m) = (sway_rad * sway, sway_m * sway);
            let (sway_rate, sway_mps) = (sway_rate * sway, sway_mps * sway);
            let desired = BodyTarget {
                position_m: n.position_m + bias_m + Vec3::Z * sway_m,
                linvel_mps: n.linvel_mps + Vec3::Z * sway_mps,
                sway_rate_radps: sway_rate,
                rotation: n.rotation
                    * Quat::from_scaled_axis(tilt_bias)
                    * Quat::from_euler(EulerRot::ZYX, sway_rad.z, sway_rad.y, sway_rad.x),
                ..n
            };
            let ahead = |dt_ahead: f32| {
                let m = self.nominal.at(t + dt_ahead as f64);
                BodyTarget {
                    position_m: m.position_m + bias_m,
                    ..m
                }
            };
            let mut cmd = controller.command(Some(cycle), &state, &desired, &ahead, self.terrain);
            for (leg, q) in cmd.q_target_rad.iter_mut().enumerate() {
                for (j, v) in q.iter_mut().enumerate() {
                    *v += warm * self.sources.actuator_noise_rad(leg, j, t);
                }
            }
            robot.set_targets(&cmd.q_target_rad);
            let w_stab = w_stab.max(1.0 - warm);
            if w_stab > 0.0 {
                let k_lin = mass * omega * omega;
                let c_lin = 2.0 * STABILISER_ZETA * mass * omega;
                let force = (n.position_m - state.position_m) * k_lin
                    + (n.linvel_mps - state.linvel_mps) * c_lin;
                let err = n.rotation * state.rotation.inverse();
                let (axis, angle) = err.to_axis_angle();
                let angle = if angle > std::f32::consts::PI {
                    angle - std::f32::consts::TAU
                } else {
                    angle
                };
                // per axis: the trunk's own roll inertia is small, so roll gets a lower rate
                let w_axis = Vec3::new(omega * ROLL_RATE_FRACTION, omega, omega);
                let k_ang = BODY_INERTIA * w_axis * w_axis;
                let c_ang = BODY_INERTIA * 2.0 * STABILISER_ZETA * w_axis;
                let w_nom = Vec3::Z * n.yaw_rate_radps;
                // in the body frame, where the per-axis gains apply
                let inv = state.rotation.inverse();
                let e_body = inv * (axis * angle);
                let r_body = inv * (w_nom - state.angvel_radps);
                let torque = state.rotation * (k_ang * e_body + c_ang * r_body);
                robot.push_base(force * w_stab, torque * w_stab);
            } else {
                // rapier keeps a body's user forces until they are reset:
                // without this the last stabilising wrench (weight 0.003 at
                // jitter 1) pushed the base for the rest of the walk
                robot.push_base(Vec3::ZERO, Vec3::ZERO);
            }
            robot.step();
            let e = Vec3::new(0.0, 0.0, n.position_m.z - state.position_m.z);
            bias_m = (bias_m + e * POSITION_KI * dt as f32).clamp(
                Vec3::splat(-POSITION_BIAS_MAX_M),
                Vec3::splat(POSITION_BIAS_MAX_M),
            );
            // the slow attitude loop: roll and pitch offsets (body frame) integrate out
            let tilt = crate::controller::rotation_error(n.rotation, state.rotation);
            let tilt = Vec3::new(tilt.x, tilt.y, 0.0);
            // (where the stabiliser is on it holds the attitude itself)
            tilt_bias = (tilt_bias - tilt * TILT_KI * (1.0 - w_stab) * dt as f32).clamp(
                Vec3::splat(-TILT_BIAS_MAX_RAD),
                Vec3::splat(TILT_BIAS_MAX_RAD),
            );
        }
        Ok((trace, resets_s))
    }

    fn sample(&self, t: f64, s: &RobotState, n: &BodyTarget) -> PoseSample {
        let rel = n.rotation.inverse() * s.rotation;
        let (yaw, pitch, roll) = rel.to_euler(EulerRot::ZYX);
        let ground = self.terrain.height_m(s.position_m.x, s.position_m.y);
        let foot_contacts = s
            .feet_m
            .map(|f| f.z - self.terrain.height_m(f.x, f.y) - FOOT_RADIUS_M < CONTACT_GAP_M);
        PoseSample {
            t_s: t,
            position_m: s.position_m,
            rotation: s.rotation,
            nominal_position_m: n.position_m,
            nominal_rotation: n.rotation,
            base_height_m: s.position_m.z - ground,
            jitter: JitterOffsets {
                roll_rad: roll,
                pitch_rad: pitch,
                yaw_rad: yaw,
                heave_m: s.position_m.z - n.position_m.z,
            },
            foot_contacts,
            joints_rad: s.q_rad,
            stand_up: false,
        }
    }

    fn check(&self, t: f64, s: &RobotState, n: &BodyTarget) -> Result<(), SimError> {
        if !(s.position_m.is_finite() && s.rotation.is_finite() && s.linvel_mps.is_finite()) {
            return Err(SimError::NonFinite { t_s: t });
        }
        let h = s.position_m.z - self.terrain.height_m(s.position_m.x, s.position_m.y);
        if !(HEIGHT_BOUNDS_M[0]..=HEIGHT_BOUNDS_M[1]).contains(&h) {
            return Err(SimError::Fell {
                t_s: t,
                why: format!(
                    "base {h:.3} m above the ground, outside [{}, {}] m",
                    HEIGHT_BOUNDS_M[0], HEIGHT_BOUNDS_M[1]
                ),
            });
        }
        let tilt = (n.rotation.inverse() * s.rotation).angle_between(Quat::IDENTITY);
        if tilt > ATTITUDE_BOUND_RAD {
            return Err(SimError::Fell {
                t_s: t,
                why: format!(
                    "trunk tilted {:.0} deg from the nominal attitude",
                    tilt.to_degrees()
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::Gait;
    use crate::nominal::Walk;
    use crate::route::Route;
    use glam::Vec2;

    /// Walks the straight route y = 0, x in [-30, 30] over `terrain`.
    fn walk_on(terrain: &Terrain, config: &EpisodeConfig) -> Result<Vec<PoseSample>, SimError> {
        let route = Route::new(vec![Vec2::new(-30.0, 0.0), Vec2::new(30.0, 0.0)]).unwrap();
        let walk = Walk::new(&route, config);
        let nominal = Nominal {
            route: &route,
            walk: &walk,
            terrain,
            base_height_m: config.base_height_m,
        };
        let sources = JitterSources::new(config.jitter, 1);
        Walker {
            config,
            sources: &sources,
            terrain,
            nominal: &nominal,
        }
        .run()
        .map(|r| r.0)
    }

    fn ten_seconds() -> EpisodeConfig {
        EpisodeConfig {
            duration_s: 10.0,
            ..Default::default()
        }
    }

    /// Largest distance between the body and its nominal pose after `t0`.
    fn max_tracking_error_m(trace: &[PoseSample]) -> f32 {
        trace
            .iter()
            .map(|p| p.position_m.distance(p.nominal_position_m))
            .fold(0.0, f32::max)
    }

    #[test]
    fn climbs_onto_and_off_a_10_cm_curb() {
        // the 10 s walk runs x = -5 .. 5: up a 10 cm kerb at x = -1, down at x = 2
        let curb = |x: f32, _y: f32| if (-1.0..2.0).contains(&x) { 0.10 } else { 0.0 };
        let terrain = Terrain::from_fn(Vec2::new(-12.0, -3.0), Vec2::new(12.0, 3.0), curb);
        let trace = walk_on(&terrain, &ten_seconds()).expect("no fall over the curb");
        let on_top = trace
            .iter()
            .find(|p| (0.4..0.6).contains(&p.position_m.x))
            .unwrap();
        assert!(
            (on_top.base_height_m - 0.31).abs() < 0.03,
            "{}",
            on_top.base_height_m
        );
        let err = max_tracking_error_m(&trace);
        // measured: 0.07 m
        assert!(err < 0.15, "tracking error {err} m");
    }

    #[test]
    fn walks_up_and_down_a_15_degree_slope() {
        let rise = 15f32.to_radians().tan();
        // up from x = -4 to 0, a plateau, down from 2 to 5
        let slope = move |x: f32, _y: f32| {
            let up = (x + 4.0).clamp(0.0, 4.0) * rise;
            let down = (x - 2.0).clamp(0.0, 3.0) * rise;
            up - down
        };
        let terrain = Terrain::from_fn(Vec2::new(-12.0, -3.0), Vec2::new(12.0, 3.0), slope);
        let trace = walk_on(&terrain, &ten_seconds()).expect("no fall on the slope");
        let climbing = trace
            .iter()
            .find(|p| (-2.6..-2.4).contains(&p.position_m.x))
            .unwrap();
        // the body pitches with the ground: nose up on the way up (negative pitch)
        let (_, pitch, _) = climbing.rotation.to_euler(EulerRot::ZYX);
        assert!(
            (pitch.to_degrees() + 15.0).abs() < 4.0,
            "pitch {}",
            pitch.to_degrees()
        );
        assert!(max_tracking_error_m(&trace) < 0.15);
    }

    #[test]
    fn walk_and_pace_gaits_walk_too() {
        let flat = Terrain::flat(0.0, 40.0);
        for (gait, speed, hz) in [(Gait::Walk, 0.5, 2.3), (Gait::Pace, 1.0, 3.5)] {
            let c = EpisodeConfig {
                gait,
                speed_mps: speed,
                gait_hz: hz,
                ..ten_seconds()
            };
            let trace = walk_on(&flat, &c).unwrap_or_else(|e| panic!("{gait:?}: {e}"));
            let last = trace.last().unwrap();
            assert!(
                last.position_m.distance(last.nominal_position_m) < 0.12,
                "{gait:?}"
            );
            // the walk keeps three feet down most of the time
            if gait == Gait::Walk {
                let three = trace
                    .iter()
                    .filter(|p| p.foot_contacts.iter().filter(|c| **c).count() >= 3)
                    .count();
                assert!(three * 2 > trace.len(), "{three} of {}", trace.len());
            }
        }
    }

    #[test]
    fn trot_contacts_alternate_in_diagonal_pairs() {
        let flat = Terrain::flat(0.0, 40.0);
        let trace = walk_on(&flat, &ten_seconds()).unwrap();
        // FR and RL are down together far more often than FR and FL
        let together = |a: usize, b: usize| {
            trace
                .iter()
                .filter(|p| p.foot_contacts[a] && p.foot_contacts[b])
                .count()
        };
        assert!(
            together(0, 3) > 3 * together(0, 1),
            "{} vs {}",
            together(0, 3),
            together(0, 1)
        );
    }
}
