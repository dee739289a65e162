//! An episode: the body's pose trace along the route, its nominal twin and the IMU.

use crate::gait::Gait;
use crate::imu::{imu_from_poses, ImuSample};
use crate::jitter::{JitterOffsets, JitterSources};
use crate::nominal::{Nominal, Walk};
use crate::route::Route;
use crate::terrain::Terrain;
use crate::walker::Walker;
use glam::{Quat, Vec3};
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
        why: String,
    },
    #[error("non-finite body state at t = {t_s:.3} s")]
    NonFinite { t_s: f64 },
    #[error("the robot fell at t = {t_s:.3} s{}: {why}", warm_up_note(*.t_s))]
    Fell { t_s: f64, why: String },
}

/// " (in the warm-up ...)" for a time before the sequence's t = 0.
fn warm_up_note(t_s: f64) -> &'static str {
    if t_s < 0.0 {
        " (in the warm-up walk before the sequence's t = 0)"
    } else {
        ""
    }
}

/// Parameters of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeConfig {
    /// Length of the sequence (s); the trace covers [-lead_s, duration_s].
    pub duration_s: f64,
    /// Commanded forward speed (m/s), 0.3-1.5.
    pub speed_mps: f32,
    /// Gait frequency (Hz), 2-4.
    pub gait_hz: f32,
    /// Footfall pattern.
    pub gait: Gait,
    /// Jitter scale: 0 smooth, 1 nominal trot, up to 4.
    pub jitter: f32,
    /// Pose trace rate (Hz), at least 200.
    pub trace_rate_hz: f64,
    /// Nominal standing height of the base above the ground (m), 0.29-0.33.
    pub base_height_m: f32,
    /// Joint position gain (N m/rad) and damping (N m s/rad).
    pub kp_nm_per_rad: f32,
    pub kd_nms_per_rad: f32,
    /// After a fall: false = stop with an error; true = stand the robot up on
    /// the nominal pose and go on (each reset is recorded).
    pub recover_falls: bool,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig {
            duration_s: 40.0,
            speed_mps: 1.0,
            gait_hz: 2.3,
            gait: Gait::Trot,
            jitter: 1.0,
            trace_rate_hz: 200.0,
            base_height_m: 0.31,
            kp_nm_per_rad: 150.0,
            kd_nms_per_rad: 10.0,
            recover_falls: false,
        }
    }
}

/// Time before t = 0 the trace covers, so the first LiDAR sweep has poses (s).
pub const LEAD_S: f64 = 0.2;
/// Physics time before the trace starts, to settle into the gait (s).
pub const WARMUP_S: f64 = 2.0;
/// Largest physics step (s); the step divides the trace period.
pub const MAX_PHYSICS_DT_S: f64 = 0.005;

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
    /// Foot on the ground, per leg FR, FL, RR, RL.
    pub foot_contacts: [bool; 4],
    /// Joint angles per leg (abduction, hip, knee) (rad).
    pub joints_rad: [[f32; 3]; 4],
    /// True for the first sample after a stand-up reset (`recover_falls`):
    /// the robot was set back on its nominal pose since the sample before,
    /// so no motion is continuous across the two.
    pub stand_up: bool,
}

/// A simulated episode.
#[derive(Clone, Debug)]
pub struct Episode {
    pub config: EpisodeConfig,
    pub trace: Vec<PoseSample>,
    pub imu: Vec<ImuSample>,
    /// Times of stand-up resets (only with `recover_falls`).
    pub resets_s: Vec<f64>,
}

impl Episode {
    /// Walks the route of `scene` for `config.duration_s` in the physics.
    pub fn simulate(
        scene: &Scene,
        config: &EpisodeConfig,
        seed: u64,
        sequence: u64,
    ) -> Result<Episode, SimError> {
        config.check()?;
        let route = Route::new(scene.route_m.clone()).ok_or(SimError::NoRoute)?;
        let sources = JitterSources::new(
            config.jitter,
            rng::derive_seed(seed, &[sequence, rng::purpose("jitter")]),
        );
        let ground = Terrain::from_scene(scene);
        let terrain = ground.with_relief(
            sources.relief_m(),
            rng::derive_seed(seed, &[sequence, rng::purpose("relief")]),
        );
        let walk = Walk::new(&route, config);
        let nominal = Nominal {
            route: &route,
            walk: &walk,
            terrain: &ground,
            base_height_m: config.base_height_m,
        };
        let (trace, resets_s) = Walker {
            config,
            sources: &sources,
            terrain: &terrain,
            nominal: &nominal,
        }
        .run()?;
        let ts: Vec<f64> = trace.iter().map(|p| p.t_s).collect();
        let ps: Vec<Vec3> = trace.iter().map(|p| p.position_m).collect();
        let rs: Vec<Quat> = trace.iter().map(|p| p.rotation).collect();
        let breaks: Vec<bool> = trace.iter().map(|p| p.stand_up).collect();
        let imu = imu_from_poses(
            &ts,
            &ps,
            &rs,
            &breaks,
            rng::derive_seed(seed, &[sequence, rng::purpose("imu")]),
        );
        Ok(Episode {
            config: config.clone(),
            trace,
            imu,
            resets_s,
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

/// Longest stance stroke the Go2's legs sweep at the standing height (m): the
/// foot travels speed x stance time under the hip; beyond this the knee
/// straightens onto its limit at the end of the stroke (measured: 0.217 m at
/// 1 m/s and 2.3 Hz trots; 0.25 m falls within 20 s).
pub const MAX_STRIDE_M: f32 = 0.22;
/// The walk is a slow gait: its swing lasts a quarter cycle (m/s).
pub const MAX_WALK_SPEED_MPS: f32 = 0.5;
/// The pace rocks on lateral pairs: it needs a quick cadence (Hz) and stays slow (m/s).
pub const MIN_PACE_HZ: f32 = 3.0;
pub const MAX_PACE_SPEED_MPS: f32 = 1.0;

impl EpisodeConfig {
    /// Checks the ranges and the gait's operating envelope.
    pub fn check(&self) -> Result<(), SimError> {
        validate(self)
    }
}

/// An f32 parameter as the f64 its shortest decimal form reads (2.3, not
/// 2.299999952316284), for error messages.
fn shortest(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

fn validate(c: &EpisodeConfig) -> Result<(), SimError> {
    let bad = |name, value: f64, why: &str| {
        Err(SimError::BadParameter {
            name,
            value,
            why: why.to_string(),
        })
    };
    if !(c.duration_s > 0.0 && c.duration_s <= 3600.0) {
        return bad("duration_s", c.duration_s, "must be in (0, 3600]");
    }
    if !(0.3..=1.5).contains(&c.speed_mps) {
        return bad("speed_mps", shortest(c.speed_mps), "must be in [0.3, 1.5]");
    }
    if !(2.0..=4.0).contains(&c.gait_hz) {
        return bad("gait_hz", shortest(c.gait_hz), "must be in [2, 4]");
    }
    if !(0.0..=4.0).contains(&c.jitter) {
        return bad("jitter", shortest(c.jitter), "must be in [0, 4]");
    }
    if c.trace_rate_hz < 200.0 || c.trace_rate_hz > 2000.0 {
        return bad("trace_rate_hz", c.trace_rate_hz, "must be in [200, 2000]");
    }
    // frames (every 0.1 s), the trace's start (-0.2 s) and the warm-up (2 s)
    // then fall on samples: a frame's pose and jitter are the samples
    // there, not a neighbour's
    if (c.trace_rate_hz / 10.0).fract() != 0.0 {
        return bad(
            "trace_rate_hz",
            c.trace_rate_hz,
            "must be a multiple of 10 Hz (the frame rate), so frames fall on trace samples",
        );
    }
    if !(0.29..=0.33).contains(&c.base_height_m) {
        return bad(
            "base_height_m",
            shortest(c.base_height_m),
            "must be in [0.29, 0.33] (RIG.md's standing heights)",
        );
    }
    if !(c.kp_nm_per_rad > 0.0 && c.kp_nm_per_rad.is_finite()) {
        return bad(
            "kp_nm_per_rad",
            shortest(c.kp_nm_per_rad),
            "must be positive",
        );
    }
    if !(c.kd_nms_per_rad >= 0.0 && c.kd_nms_per_rad.is_finite()) {
        return bad("kd_nms_per_rad", shortest(c.kd_nms_per_rad), "must be >= 0");
    }
    match c.gait {
        Gait::Walk if c.speed_mps > MAX_WALK_SPEED_MPS => {
            return bad(
                "speed_mps",
                shortest(c.speed_mps),
                "the walk gait goes up to 0.5 m/s; trot faster",
            );
        }
        Gait::Pace if c.gait_hz < MIN_PACE_HZ => {
            return bad(
                "gait_hz",
                shortest(c.gait_hz),
                "the pace needs at least 3 Hz (its lateral pairs leave one side unsupported)",
            );
        }
        Gait::Pace if c.speed_mps > MAX_PACE_SPEED_MPS => {
            return bad(
                "speed_mps",
                shortest(c.speed_mps),
                "the pace goes up to 1.0 m/s",
            );
        }
        _ => {}
    }
    let stride = c.speed_mps * c.gait.duty() / c.gait_hz;
    if stride > MAX_STRIDE_M {
        return Err(SimError::BadParameter {
            name: "speed_mps",
            value: shortest(c.speed_mps),
            why: format!(
                "at {} Hz the stance stroke is {stride:.3} m, longer than the legs' {MAX_STRIDE_M} m; \
                 raise gait_hz to at least {:.2} or slow down",
                c.gait_hz,
                c.speed_mps * c.gait.duty() / MAX_STRIDE_M
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::BodyMotion;
    use kennel_scenes::{Lighting, SceneType};

    #[test]
    fn trots_40_s_on_every_scene_type_inside_the_rig_bands_and_clear_of_actors() {
        // measured with the trot's sway (scene seed 1; campus): roll RMS
        // 1.39 deg, pitch RMS 1.02, yaw RMS 0.64, heave amplitude 0.80 cm;
        // at f roll 1.71 and yaw 0.74 deg, at 2f pitch 1.08 deg and the bob
        // 0.69 cm (20 s on campus, urban street, forest: roll 1.71-1.81,
        // pitch 1.07-1.11, yaw 0.71-0.82, bob 0.69-0.79)
        for t in SceneType::ALL {
            let scene = Scene::generate(t, Lighting::Day, 1).unwrap();
            let cfg = EpisodeConfig::default();
            let ep = Episode::simulate(&scene, &cfg, 1, 0).unwrap_or_else(|e| panic!("{t}: {e}"));
            assert_eq!(ep.trace.len(), 8041, "{t}: (40 + 0.2) s at 200 Hz");
            let start = ep.sample_at(0.0).nominal_position_m;
            let end = ep.trace.last().unwrap().nominal_position_m;
            assert!(
                (start.truncate().distance(end.truncate()) - 40.0).abs() < 0.02,
                "{t}"
            );
            let actual_m = ep
                .sample_at(0.0)
                .position_m
                .distance(ep.trace.last().unwrap().position_m);
            assert!(
                (actual_m - 40.0).abs() < 0.3,
                "{t}: the body walked {actual_m} m"
            );
            // RIG.md's trot bands: roll +-1-3 deg at f (RMS 0.71-2.12), pitch
            // +-0.5-2 deg at 2f (RMS 0.35-1.41), yaw +-0.5-1 deg at f, heave
            // +-0.5-1.5 cm at 2f: at their frequencies, where slow sway and
            // broadband noise do not count
            let m = BodyMotion::of(&ep.trace, cfg.gait_hz);
            assert!((0.71..2.12).contains(&m.roll_rms_deg), "{t}: {m:?}");
            assert!((0.35..1.41).contains(&m.pitch_rms_deg), "{t}: {m:?}");
            assert!((0.005..0.015).contains(&m.heave_amplitude_m), "{t}: {m:?}");
            assert!((1.0..3.0).contains(&m.roll_at_f_deg), "{t}: {m:?}");
            assert!((0.5..2.0).contains(&m.pitch_at_2f_deg), "{t}: {m:?}");
            assert!((0.5..1.0).contains(&m.yaw_at_f_deg), "{t}: {m:?}");
            assert!((0.005..0.015).contains(&m.heave_at_2f_m), "{t}: {m:?}");
            // in the route's corridor (clear of static obstacles by
            // construction) and away from every actor
            let (route_y, centre_y) = (scene.route_m[0].y, scene.corridor_centre_y_m);
            for p in ep.trace.iter().step_by(20) {
                let off = (p.position_m.y - route_y).abs();
                assert!(off < 0.1, "{t}: {off} m off the route");
                let edge = scene.corridor_half_width_m - (p.position_m.y - centre_y).abs();
                assert!(edge > 0.4, "{t}: {edge} m from the corridor's edge");
                let d = scene.nearest_actor_m(p.position_m.truncate(), p.t_s);
                assert!(d > 0.6, "{t}: within {d} m of an actor at {} s", p.t_s);
            }
        }
    }

    #[test]
    fn the_jitter_knob_grows_the_motion_and_changes_nothing_else() {
        let scene = Scene::generate(SceneType::Campus, Lighting::Day, 1).unwrap();
        let mut last: Option<(Episode, BodyMotion)> = None;
        for s in [0.0, 0.5, 1.0, 2.0, 4.0] {
            let cfg = EpisodeConfig {
                duration_s: 20.0,
                jitter: s,
                ..Default::default()
            };
            let ep = Episode::simulate(&scene, &cfg, 1, 0).unwrap_or_else(|e| panic!("{s}: {e}"));
            let m = BodyMotion::of(&ep.trace, cfg.gait_hz);
            if s == 0.0 {
                // measured: roll 0.02, pitch 0.03 deg RMS, heave 0.02 cm
                assert!(m.roll_rms_deg < 0.15 && m.pitch_rms_deg < 0.2, "{m:?}");
                assert!(m.heave_amplitude_m < 0.001, "{m:?}");
                assert!(
                    m.roll_mean_deg.abs() < 0.05 && m.pitch_mean_deg.abs() < 0.05,
                    "{m:?}"
                );
            }
            if let Some((prev, pm)) = &last {
                assert_eq!(prev.trace.len(), ep.trace.len());
                for (a, b) in prev.trace.iter().zip(&ep.trace) {
                    assert_eq!(a.t_s, b.t_s);
                    assert_eq!(
                        a.nominal_position_m, b.nominal_position_m,
                        "the route moved"
                    );
                    assert_eq!(a.nominal_rotation, b.nominal_rotation);
                }
                assert!(
                    m.roll_rms_deg > pm.roll_rms_deg,
                    "roll at {s}: {m:?} vs {pm:?}"
                );
                assert!(
                    m.pitch_rms_deg > pm.pitch_rms_deg,
                    "pitch at {s}: {m:?} vs {pm:?}"
                );
                assert!(
                    m.heave_rms_m > pm.heave_rms_m,
                    "heave at {s}: {m:?} vs {pm:?}"
                );
                // and the trot's own rocking, at the gait frequency
                assert!(
                    m.roll_at_f_deg > 1.2 * pm.roll_at_f_deg,
                    "roll at f at {s}: {m:?} vs {pm:?}"
                );
            }
            last = Some((ep, m));
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_trace_and_another_seed_another() {
        let scene = Scene::generate(SceneType::Forest, Lighting::Day, 3).unwrap();
        let cfg = EpisodeConfig {
            duration_s: 4.0,
            ..Default::default()
        };
        let a = Episode::simulate(&scene, &cfg, 9, 0).unwrap();
        let b = Episode::simulate(&scene, &cfg, 9, 0).unwrap();
        assert_eq!(a.trace, b.trace);
        assert_eq!(a.imu, b.imu);
        let c = Episode::simulate(&scene, &cfg, 10, 0).unwrap();
        assert_ne!(a.trace, c.trace);
        // the nominal path does not depend on the seed
        assert_eq!(
            a.trace[400].nominal_position_m,
            c.trace[400].nominal_position_m
        );
    }

    #[test]
    fn bad_gains_fall_and_are_reported_or_recovered() {
        let scene = Scene::generate(SceneType::Campus, Lighting::Day, 1).unwrap();
        let soft = EpisodeConfig {
            duration_s: 3.0,
            kp_nm_per_rad: 8.0,
            kd_nms_per_rad: 0.2,
            ..Default::default()
        };
        match Episode::simulate(&scene, &soft, 1, 0) {
            Err(SimError::Fell { t_s, why }) => {
                assert!(t_s < 3.0, "{t_s}");
                let msg = SimError::Fell { t_s, why }.to_string();
                assert!(msg.contains("fell at t ="), "{msg}");
                assert_eq!(msg.contains("warm-up"), t_s < 0.0, "{msg}");
            }
            other => panic!("soft legs did not fall: {:?}", other.map(|e| e.trace.len())),
        }
        let recovering = EpisodeConfig {
            recover_falls: true,
            ..soft
        };
        let ep = Episode::simulate(&scene, &recovering, 1, 0).unwrap();
        assert!(!ep.resets_s.is_empty());
        assert_eq!(ep.trace.len(), 641);
        // each reset in the trace's span marks the first sample after it
        let marked: Vec<f64> = ep
            .trace
            .iter()
            .filter(|p| p.stand_up)
            .map(|p| p.t_s)
            .collect();
        let dt = 1.0 / recovering.trace_rate_hz;
        let in_span: Vec<f64> = ep
            .resets_s
            .iter()
            .copied()
            .filter(|&t| t > ep.trace[0].t_s)
            .collect();
        assert!(!in_span.is_empty());
        assert_eq!(marked.len(), in_span.len(), "{marked:?} {:?}", ep.resets_s);
        for (m, r) in marked.iter().zip(&in_span) {
            assert!(
                *m >= *r - 1e-9 && *m < *r + dt,
                "sample {m} after reset {r}"
            );
        }
        // and the IMU reads no jump across them
        assert!(
            ep.imu.iter().all(|s| s.gyro_radps.length() < 30.0),
            "a gyro jump"
        );
        assert!(ep
            .trace
            .iter()
            .all(|p| p.position_m.is_finite() && p.rotation.is_finite()));
    }

    #[test]
    fn long_walks_turn_at_the_route_end_and_keep_moving() {
        let scene = Scene::generate(SceneType::Campus, Lighting::Day, 2).unwrap();
        // 1.5 m/s for 100 s on a 60 m route: there and back with two turns
        // in place (a cycle of 90 s), then on into the next cycle, where the
        // nominal yaw wraps by a full turn; 1.5 m/s needs a quicker cadence
        // than the default
        let cfg = EpisodeConfig {
            duration_s: 100.0,
            speed_mps: 1.5,
            gait_hz: 3.5,
            ..Default::default()
        };
        let ep = Episode::simulate(&scene, &cfg, 1, 0).unwrap();
        let x = |t: f64| ep.sample_at(t).nominal_position_m.x;
        // the route runs either way along x
        let (start, end) = (scene.route_m[0].x, scene.route_m.last().unwrap().x);
        let way = (end - start).signum();
        // a leg lasts 60 m / 1.5 m/s plus 2 s for speeding up and slowing down
        assert!(
            (x(0.0) - start).abs() < 0.01,
            "starts at the route's start: {}",
            x(0.0)
        );
        assert!(
            (x(42.0) - end).abs() < 0.01,
            "reaches the end at 42 s: {}",
            x(42.0)
        );
        assert!((x(44.5) - end).abs() < 0.01, "turns in place");
        assert!((x(60.0) - x(50.0)) * way < 0.0, "walks back");
        assert!((x(98.0) - x(94.0)) * way > 0.0, "and out again");
        // the body itself turned round and follows, past the cycle's end too
        let fwd = |t: f64| ep.sample_at(t).rotation * glam::Vec3::X;
        assert!(
            fwd(20.0).x * way > 0.98 && fwd(60.0).x * way < -0.98 && fwd(98.0).x * way > 0.98,
            "{} {} {}",
            fwd(20.0),
            fwd(60.0),
            fwd(98.0)
        );
        for t in [60.0, 95.0, 99.0] {
            let p = ep.sample_at(t);
            assert!(p.position_m.distance(p.nominal_position_m) < 0.15, "{t} s");
            let tilt = p.nominal_rotation.angle_between(p.rotation).to_degrees();
            assert!(tilt < 6.0, "{tilt} deg off the nominal attitude at {t} s");
        }
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let scene = Scene::generate(SceneType::Forest, Lighting::Day, 2).unwrap();
        let check = |cfg: EpisodeConfig, key: &str| {
            let e = Episode::simulate(&scene, &cfg, 1, 0).unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
            e.to_string()
        };
        check(
            EpisodeConfig {
                gait_hz: 9.0,
                ..Default::default()
            },
            "gait_hz",
        );
        let msg = check(
            EpisodeConfig {
                speed_mps: 1.5,
                ..Default::default()
            },
            "speed_mps",
        );
        assert!(msg.contains("raise gait_hz to at least 3.41"), "{msg}");
        check(
            EpisodeConfig {
                gait: Gait::Walk,
                speed_mps: 0.6,
                gait_hz: 3.0,
                ..Default::default()
            },
            "walk gait",
        );
        check(
            EpisodeConfig {
                kp_nm_per_rad: -1.0,
                ..Default::default()
            },
            "kp_nm_per_rad",
        );
    }
}
