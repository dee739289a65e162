//! An episode: the body's pose trace along the route, its nominal twin and the IMU.

use crate::imu::{imu_from_poses, ImuSample};
use crate::jitter::{JitterModel, JitterOffsets};
use crate::route::Route;
use glam::{EulerRot, Quat, Vec3};
use kennel_scenes::{rng, Scene};
use serde::{Deserialize, Serialize};

/// Errors of a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("the scene has no usable route (needs at least two points)")]
    NoRoute,
    #[error("invalid episode parameter {name} = {value}: {why}")]
    BadParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("non-finite body state at t = {t_s:.3} s")]
    NonFinite { t_s: f64 },
    #[error("the robot fell at t = {t_s:.3} s: {why}")]
    Fell { t_s: f64, why: String },
}

/// Parameters of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeConfig {
    /// Length of the sequence (s); the trace covers [-lead_s, duration_s].
    pub duration_s: f64,
    /// Commanded forward speed (m/s), 0.3-1.5.
    pub speed_mps: f32,
    /// Trot frequency (Hz), 2-4.
    pub gait_hz: f32,
    /// Jitter scale: 0 smooth, 1 nominal trot, up to 4.
    pub jitter: f32,
    /// Pose trace rate (Hz), at least 200.
    pub trace_rate_hz: f64,
    /// Nominal standing height of the base above the ground (m), 0.29-0.33.
    pub base_height_m: f32,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig {
            duration_s: 40.0,
            speed_mps: 1.0,
            gait_hz: 2.3,
            jitter: 1.0,
            trace_rate_hz: 200.0,
            base_height_m: 0.31,
        }
    }
}

/// Time before t = 0 the trace covers, so the first LiDAR sweep has poses (s).
pub const LEAD_S: f64 = 0.2;

/// One sample of the pose trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    pub t_s: f64,
    /// world_from_base translation (m).
    pub position_m: Vec3,
    /// world_from_base rotation.
    pub rotation: Quat,
    /// The smooth nominal pose at the same time.
    pub nominal_position_m: Vec3,
    pub nominal_rotation: Quat,
    /// Height of the base above the ground under it (m).
    pub base_height_m: f32,
    /// Actual minus nominal.
    pub jitter: JitterOffsets,
    /// Stance (true) or swing per leg FR, FL, RR, RL (trot: diagonal pairs).
    pub foot_contacts: [bool; 4],
}

/// A simulated episode.
#[derive(Clone, Debug)]
pub struct Episode {
    pub config: EpisodeConfig,
    pub trace: Vec<PoseSample>,
    pub imu: Vec<ImuSample>,
}

impl Episode {
    /// Walks the route of `scene` for `config.duration_s`.
    pub fn simulate(
        scene: &Scene,
        config: &EpisodeConfig,
        seed: u64,
        sequence: u64,
    ) -> Result<Episode, SimError> {
        validate(config)?;
        let route = Route::new(scene.route_m.clone()).ok_or(SimError::NoRoute)?;
        let mut r = rng::stream(seed, &[sequence, rng::purpose("jitter")]);
        let jitter = JitterModel::new(
            config.jitter,
            config.gait_hz,
            -LEAD_S as f32,
            (config.duration_s + LEAD_S) as f32,
            &mut r,
        );
        let dt = 1.0 / config.trace_rate_hz;
        let n = ((config.duration_s + LEAD_S) / dt).round() as usize + 1;
        let walk = Walk::new(&route, config);
        let mut trace = Vec::with_capacity(n);
        let (start, _, _) = walk.at(0.0);
        let mut ground_prev = scene.ground_height_m(route.at(start).0.x, route.at(start).0.y, 2.0);
        for k in 0..n {
            let t = -LEAD_S + k as f64 * dt;
            let (s, heading, yaw_extra) = walk.at(t);
            let (xy, tangent) = route.at(s);
            let yaw = tangent.y.atan2(tangent.x) + yaw_extra;
            // smooth the ground under the body over its length (front and rear hips +-0.19 m)
            let probe = |ds: f32| {
                let (p, _) = route.at(s + heading * ds);
                scene.ground_height_m(p.x, p.y, ground_prev + 0.6)
            };
            let (front, mid, rear) = (probe(0.19), probe(0.0), probe(-0.19));
            let ground = (front + 2.0 * mid + rear) * 0.25;
            ground_prev = ground;
            let nominal_pitch = -((front - rear) / 0.38).atan();
            let nominal_position_m = Vec3::new(xy.x, xy.y, ground + config.base_height_m);
            let nominal_rotation = Quat::from_euler(EulerRot::ZYX, yaw, nominal_pitch, 0.0);
            let j = jitter.at(t as f32);
            let position_m = nominal_position_m + Vec3::Z * j.heave_m;
            let rotation = Quat::from_euler(
                EulerRot::ZYX,
                yaw + j.yaw_rad,
                nominal_pitch + j.pitch_rad,
                j.roll_rad,
            );
            let phase = (config.gait_hz as f64 * t.max(0.0)).fract();
            let pair_a = t < 0.0 || phase < 0.5;
            let sample = PoseSample {
                t_s: t,
                position_m,
                rotation,
                nominal_position_m,
                nominal_rotation,
                base_height_m: position_m.z - mid,
                jitter: j,
                foot_contacts: [pair_a, !pair_a || t < 0.0, !pair_a || t < 0.0, pair_a],
            };
            check(&sample)?;
            trace.push(sample);
        }
        let ts: Vec<f64> = trace.iter().map(|p| p.t_s).collect();
        let ps: Vec<Vec3> = trace.iter().map(|p| p.position_m).collect();
        let rs: Vec<Quat> = trace.iter().map(|p| p.rotation).collect();
        let imu = imu_from_poses(
            &ts,
            &ps,
            &rs,
            rng::derive_seed(seed, &[sequence, rng::purpose("imu")]),
        );
        Ok(Episode {
            config: config.clone(),
            trace,
            imu,
        })
    }

    /// Interpolated (actual, nominal) world_from_base at `t_s`.
    pub fn pose_at(&self, t_s: f64) -> (Vec3, Quat, Vec3, Quat) {
        let dt = 1.0 / self.config.trace_rate_hz;
        let u = ((t_s + LEAD_S) / dt).clamp(0.0, (self.trace.len() - 1) as f64);
        let i = (u.floor() as usize).min(self.trace.len() - 2);
        let f = (u - i as f64) as f32;
        let (a, b) = (&self.trace[i], &self.trace[i + 1]);
        (
            a.position_m.lerp(b.position_m, f),
            a.rotation.slerp(b.rotation, f),
            a.nominal_position_m.lerp(b.nominal_position_m, f),
            a.nominal_rotation.slerp(b.nominal_rotation, f),
        )
    }

    /// The trace sample nearest to `t_s`.
    pub fn sample_at(&self, t_s: f64) -> &PoseSample {
        let dt = 1.0 / self.config.trace_rate_hz;
        let i = ((t_s + LEAD_S) / dt)
            .round()
            .clamp(0.0, (self.trace.len() - 1) as f64) as usize;
        &self.trace[i]
    }
}

/// Time to turn around in place at a route end (s).
pub const TURN_S: f64 = 3.0;

/// The nominal walk along the route: centred on it when the walk is shorter than
/// the route; otherwise back and forth with a turn in place at each end.
struct Walk {
    length_m: f64,
    speed_mps: f64,
    t0_s: f64,
}

impl Walk {
    fn new(route: &Route, c: &EpisodeConfig) -> Walk {
        let length_m = route.length_m() as f64;
        let walk_m = c.speed_mps as f64 * c.duration_s;
        let s0 = ((length_m - walk_m) * 0.5).max(0.0);
        Walk {
            length_m,
            speed_mps: c.speed_mps as f64,
            t0_s: s0 / c.speed_mps as f64,
        }
    }

    /// (arc length, heading along the route +1 / -1, yaw added to the route's tangent) at t.
    fn at(&self, t_s: f64) -> (f32, f32, f32) {
        let leg = self.length_m / self.speed_mps;
        let c = (t_s.max(0.0) + self.t0_s).rem_euclid(2.0 * leg + 2.0 * TURN_S);
        let pi = std::f64::consts::PI;
        let (s, heading, yaw) = if c < leg {
            (self.speed_mps * c, 1.0, 0.0)
        } else if c < leg + TURN_S {
            (self.length_m, 1.0, pi * (c - leg) / TURN_S)
        } else if c < 2.0 * leg + TURN_S {
            (
                self.length_m - self.speed_mps * (c - leg - TURN_S),
                -1.0,
                pi,
            )
        } else {
            (0.0, -1.0, pi + pi * (c - 2.0 * leg - TURN_S) / TURN_S)
        };
        (s as f32, heading, yaw as f32)
    }
}

fn validate(c: &EpisodeConfig) -> Result<(), SimError> {
    let bad = |name, value: f64, why| Err(SimError::BadParameter { name, value, why });
    if !(c.duration_s > 0.0 && c.duration_s <= 3600.0) {
        return bad("duration_s", c.duration_s, "must be in (0, 3600]");
    }
    if !(0.3..=1.5).contains(&c.speed_mps) {
        return bad("speed_mps", c.speed_mps as f64, "must be in [0.3, 1.5]");
    }
    if !(2.0..=4.0).contains(&c.gait_hz) {
        return bad("gait_hz", c.gait_hz as f64, "must be in [2, 4]");
    }
    if !(0.0..=4.0).contains(&c.jitter) {
        return bad("jitter", c.jitter as f64, "must be in [0, 4]");
    }
    if c.trace_rate_hz < 200.0 || c.trace_rate_hz > 2000.0 {
        return bad("trace_rate_hz", c.trace_rate_hz, "must be in [200, 2000]");
    }
    if !(0.2..=0.4).contains(&c.base_height_m) {
        return bad(
            "base_height_m",
            c.base_height_m as f64,
            "must be in [0.2, 0.4]",
        );
    }
    Ok(())
}

fn check(s: &PoseSample) -> Result<(), SimError> {
    if !(s.position_m.is_finite() && s.rotation.is_finite()) {
        return Err(SimError::NonFinite { t_s: s.t_s });
    }
    if !(0.1..=0.6).contains(&s.base_height_m) {
        return Err(SimError::Fell {
            t_s: s.t_s,
            why: format!("base height {:.3} m out of [0.1, 0.6]", s.base_height_m),
        });
    }
    let (_, pitch, roll) = s.rotation.to_euler(EulerRot::ZYX);
    if pitch.abs() > 0.6 || roll.abs() > 0.6 {
        return Err(SimError::Fell {
            t_s: s.t_s,
            why: format!(
                "attitude roll {:.2} pitch {:.2} rad out of bounds",
                roll, pitch
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_scenes::{Lighting, SceneType};

    #[test]
    fn walks_every_scene_type_and_is_deterministic() {
        for t in SceneType::ALL {
            let scene = Scene::generate(t, Lighting::Day, 2).unwrap();
            let cfg = EpisodeConfig {
                duration_s: 4.0,
                ..Default::default()
            };
            let a = Episode::simulate(&scene, &cfg, 9, 0).unwrap();
            let b = Episode::simulate(&scene, &cfg, 9, 0).unwrap();
            assert_eq!(a.trace, b.trace);
            assert_eq!(a.trace.len(), 841);
            let dist = a
                .trace
                .last()
                .unwrap()
                .nominal_position_m
                .truncate()
                .distance(a.sample_at(0.0).nominal_position_m.truncate());
            assert!((dist - 4.0).abs() < 0.01, "{t}: walked {dist} m");
        }
    }

    #[test]
    fn jitter_zero_keeps_the_route_and_only_the_body_moves() {
        let scene = Scene::generate(SceneType::UrbanStreet, Lighting::Day, 2).unwrap();
        let c0 = EpisodeConfig {
            duration_s: 3.0,
            jitter: 0.0,
            ..Default::default()
        };
        let c2 = EpisodeConfig {
            jitter: 2.0,
            ..c0.clone()
        };
        let a = Episode::simulate(&scene, &c0, 1, 0).unwrap();
        let b = Episode::simulate(&scene, &c2, 1, 0).unwrap();
        for (x, y) in a.trace.iter().zip(&b.trace) {
            assert_eq!(x.nominal_position_m, y.nominal_position_m);
            assert_eq!(x.position_m, x.nominal_position_m);
        }
    }

    #[test]
    fn long_walks_turn_at_the_route_end_and_keep_moving() {
        let scene = Scene::generate(SceneType::Campus, Lighting::Day, 2).unwrap();
        // 1.5 m/s for 90 s = 135 m on a 60 m route: there and back with two turns
        let cfg = EpisodeConfig {
            duration_s: 90.0,
            speed_mps: 1.5,
            ..Default::default()
        };
        let ep = Episode::simulate(&scene, &cfg, 1, 0).unwrap();
        let x = |t: f64| ep.sample_at(t).nominal_position_m.x;
        assert!(
            (x(0.0) - (-30.0)).abs() < 0.01,
            "starts at the route's start: {}",
            x(0.0)
        );
        assert!(
            (x(40.0) - 30.0).abs() < 0.01,
            "reaches the end at 40 s: {}",
            x(40.0)
        );
        assert!((x(43.0) - 30.0).abs() < 0.01, "turns in place");
        assert!(x(60.0) < x(50.0), "walks back");
        let fwd = |t: f64| ep.sample_at(t).nominal_rotation * glam::Vec3::X;
        assert!(fwd(20.0).x > 0.99 && fwd(60.0).x < -0.99);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let scene = Scene::generate(SceneType::Forest, Lighting::Day, 2).unwrap();
        let cfg = EpisodeConfig {
            gait_hz: 9.0,
            ..Default::default()
        };
        let e = Episode::simulate(&scene, &cfg, 1, 0).unwrap_err();
        assert!(e.to_string().contains("gait_hz"), "{e}");
    }
}
