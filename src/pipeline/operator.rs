//! The data-collection operator who walks behind the robot (RIG.md: in
//! almost every frame), keyframed at 10 Hz for the scene's actors.
//!
//! He walks towards his place, [`OPERATOR_BEHIND_M`] behind the robot's
//! smooth pose and [`OPERATOR_SIDE_M`] to its side towards the corridor's
//! middle, at up to [`OPERATOR_MAX_SPEED_MPS`], inside the route's corridor
//! (which is clear of static objects) less his own radius, and never into
//! the robot's footprint. While the robot turns in place at a route's end he
//! waits; then it walks back towards him and he passes it along its flank
//! to his place behind it. A place rigidly fixed to the robot swung him
//! round a 1.8 m semicircle in the turn, through parked cars and hedges
//! beside the corridor at up to 2.9 m/s.

use glam::{Vec2, Vec3};
use kennel_scenes::Scene;
use kennel_sim::Episode;

/// The operator's place behind the robot's base (m) and to its side.
pub const OPERATOR_BEHIND_M: f32 = 1.8;
pub const OPERATOR_SIDE_M: f32 = 0.35;
/// Instance id of the operator.
pub const OPERATOR_INSTANCE: u16 = 60_000;
/// His top walking speed (m/s: a brisk walk, above the robot's 1.5).
pub const OPERATOR_MAX_SPEED_MPS: f32 = 2.0;
/// His fastest turn (rad/s: half a turn in a second).
pub const OPERATOR_TURN_RATE_RADPS: f32 = std::f32::consts::PI;
/// His radius (m): half his shoulders' width and some room.
pub const OPERATOR_RADIUS_M: f32 = 0.3;
/// The robot's footprint about its base, half length and half width (m:
/// the Go2's 0.70 x 0.31 m with its legs).
const ROBOT_HALF_EXTENT_M: Vec2 = Vec2::new(0.35, 0.16);
/// Steps per 0.1 s key.
const STEPS_PER_KEY: usize = 5;

/// The operator's actor along `episode` in `scene`.
pub fn operator_behind(scene: &Scene, episode: &Episode) -> kennel_scenes::actors::Actor {
    let keys = operator_keys(scene, episode)
        .into_iter()
        .map(|(t, xy, yaw)| {
            let (_, _, p, _) = episode.pose_at(t);
            let z = scene.ground_height_m(xy.x, xy.y, p.z + 0.3);
            (t, Vec3::new(xy.x, xy.y, z), yaw)
        })
        .collect();
    kennel_scenes::actors::operator(OPERATOR_INSTANCE, keys)
}

/// The operator's keys: time, ground position (world x, y) and heading.
pub fn operator_keys(scene: &Scene, episode: &Episode) -> Vec<(f64, Vec2, f32)> {
    let t_end = episode.trace.last().map_or(0.0, |p| p.t_s);
    let t_start = episode.trace.first().map_or(0.0, |p| p.t_s);
    let n = ((t_end - t_start) * 10.0).ceil() as usize + 1;
    let dt = 0.1 / STEPS_PER_KEY as f64;
    let (lo, hi) = corridor_band(scene);
    let robot = |t: f64| {
        let (_, _, p, r) = episode.pose_at(t.min(t_end));
        let fwd = (r * Vec3::X).truncate().normalize_or(Vec2::X);
        (p.truncate(), fwd)
    };
    // on the robot's side towards the corridor's middle, where it is wider
    let centre = scene.corridor_centre_y_m;
    // (wider, clear of the robot's flank, while he is not behind it)
    let place = |(p, fwd): (Vec2, Vec2), at: Vec2| {
        let side = fwd.perp() * (fwd.perp().y * (centre - p.y)).signum();
        let side = match side.is_nan() || side == Vec2::ZERO {
            true => fwd.perp(),
            false => side,
        };
        let behind = (at - p).dot(fwd) < -(ROBOT_HALF_EXTENT_M.x + OPERATOR_RADIUS_M + 0.1);
        let offset = match behind {
            true => OPERATOR_SIDE_M,
            false => ROBOT_HALF_EXTENT_M.y + OPERATOR_RADIUS_M + 0.1,
        };
        p - fwd * OPERATOR_BEHIND_M + side * offset
    };
    let inside = |q: Vec2| Vec2::new(q.x, q.y.clamp(lo, hi));
    let (r0, f0) = robot(t_start);
    let mut at = inside(place((r0, f0), r0 - f0 * OPERATOR_BEHIND_M));
    let mut yaw = f0.y.atan2(f0.x);
    let mut keys = Vec::with_capacity(n);
    for k in 0..n {
        let t = (t_start + k as f64 * 0.1).min(t_end);
        if k > 0 {
            for s in 1..=STEPS_PER_KEY {
                let ts = (t - 0.1 + s as f64 * dt).min(t_end);
                let (p, fwd) = robot(ts);
                // he waits while the robot turns in place (its base still),
                // then passes it along its flank
                let moving = robot(ts + 0.05).0.distance(robot(ts - 0.05).0) > 0.02;
                let to = match moving {
                    true => inside(place((p, fwd), at)) - at,
                    false => Vec2::ZERO,
                };
                let max = OPERATOR_MAX_SPEED_MPS * dt as f32;
                let step = to.clamp_length_max(max);
                let next = clear_of_robot(at + step, p, fwd, (lo, hi));
                // he faces the robot's way while behind it, else where he
                // walks (standing, he keeps his heading), turning at most
                // OPERATOR_TURN_RATE_RADPS
                let behind = (next - p).dot(fwd) < -(ROBOT_HALF_EXTENT_M.x + OPERATOR_RADIUS_M);
                let want = match (behind, step.length() > 0.001) {
                    (true, _) => Some(fwd.y.atan2(fwd.x)),
                    (false, true) => Some(step.y.atan2(step.x)),
                    (false, false) => None,
                };
                if let Some(w) = want {
                    let turn = (w - yaw + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
                        - std::f32::consts::PI;
                    let most = OPERATOR_TURN_RATE_RADPS * dt as f32;
                    yaw += turn.clamp(-most, most);
                }
                at = next;
            }
        }
        // (the last key is the trace's end, once)
        if keys.last().is_none_or(|k: &(f64, Vec2, f32)| t > k.0) {
            keys.push((t, at, yaw));
        }
    }
    keys
}

/// The band of y the operator's centre keeps inside the route's corridor.
fn corridor_band(scene: &Scene) -> (f32, f32) {
    let (c, hw) = (scene.corridor_centre_y_m, scene.corridor_half_width_m);
    let room = (hw - OPERATOR_RADIUS_M).max(0.0);
    (c - room, c + room)
}

/// `q` moved out of the robot's footprint (base `p`, heading `fwd`, grown by
/// the operator's radius) to its nearest side that lies in the band: a step
/// at a time the robot, walking or turning, only nudges him.
fn clear_of_robot(q: Vec2, p: Vec2, fwd: Vec2, (lo, hi): (f32, f32)) -> Vec2 {
    let half = ROBOT_HALF_EXTENT_M + Vec2::splat(OPERATOR_RADIUS_M);
    let d = q - p;
    let (along, across) = (d.dot(fwd), d.dot(fwd.perp()));
    if along.abs() >= half.x || across.abs() >= half.y {
        return q;
    }
    let at = |a: f32, c: f32| p + fwd * a + fwd.perp() * c;
    [
        at(half.x, across),
        at(-half.x, across),
        at(along, half.y),
        at(along, -half.y),
    ]
    .into_iter()
    // (a side on the band's edge is in it: to the float)
    .filter(|v| (lo - 1e-3..=hi + 1e-3).contains(&v.y))
    .map(|v| Vec2::new(v.x, v.y.clamp(lo, hi)))
    .min_by(|a, b| a.distance(q).total_cmp(&b.distance(q)))
    .unwrap_or(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_scenes::{Lighting, SceneType};
    use kennel_sim::EpisodeConfig;

    #[test]
    fn the_operator_keeps_to_the_corridor_and_out_of_the_robot_through_a_turn() {
        // 70 s at 1 m/s on the 60 m route: there, a 3 s turn in place, and
        // back (the rigid place swung him 1.8 m to the side at mid-turn,
        // into parked cars in 4 of 8 residential seeds)
        // (and at 0.35 m/s, where a step of his fell under the old heading
        // threshold: he followed facing away after the turn)
        for (t, seed, speed_mps, duration_s) in [
            (SceneType::Residential, 3, 1.0, 70.0),
            (SceneType::Residential, 8, 1.0, 70.0),
            (SceneType::UrbanStreet, 1, 1.0, 70.0),
            (SceneType::Campus, 2, 1.0, 70.0),
            (SceneType::Campus, 2, 0.35, 185.0),
        ] {
            let scene = Scene::generate(t, Lighting::Day, seed).unwrap();
            let cfg = EpisodeConfig {
                duration_s,
                speed_mps,
                ..Default::default()
            };
            let ep = Episode::simulate(&scene, &cfg, 1, 0).unwrap();
            let keys = operator_keys(&scene, &ep);
            let (lo, hi) = corridor_band(&scene);
            let (mut behind, mut behind_for) = (0, 0);
            for (k, &(time, at, _)) in keys.iter().enumerate() {
                assert!(
                    (lo - 1e-4..=hi + 1e-4).contains(&at.y),
                    "{t:?}: at {time} s y {} outside {lo}..{hi}",
                    at.y
                );
                let (_, _, p, r) = ep.pose_at(time);
                let fwd = (r * Vec3::X).truncate().normalize();
                let d = at - p.truncate();
                let half = ROBOT_HALF_EXTENT_M + Vec2::splat(OPERATOR_RADIUS_M);
                assert!(
                    d.dot(fwd).abs() >= half.x - 1e-4 || d.dot(fwd.perp()).abs() >= half.y - 1e-4,
                    "{t:?}: in the robot's footprint at {time} s"
                );
                behind += usize::from(d.dot(fwd) < -1.0);
                // facing the robot's way once behind it a second (half a
                // turn takes him one)
                behind_for = if d.dot(fwd) < -1.0 { behind_for + 1 } else { 0 };
                let yaw = keys[k].2;
                if behind_for > 10 {
                    let facing = Vec2::new(yaw.cos(), yaw.sin()).dot(fwd);
                    assert!(facing > 0.0, "{t:?}: facing away at {time} s");
                }
                if k > 0 {
                    let turn = (yaw - keys[k - 1].2 + std::f32::consts::PI)
                        .rem_euclid(std::f32::consts::TAU)
                        - std::f32::consts::PI;
                    assert!(
                        turn.abs() <= OPERATOR_TURN_RATE_RADPS * 0.1 + 1e-4,
                        "{t:?}: turned {turn} rad in a key at {time} s"
                    );
                    let v = (at - keys[k - 1].1).length() / (time - keys[k - 1].0) as f32;
                    assert!(
                        v <= 2.5, // his own 2 m/s and the robot's nudges as it passes
                        "{t:?}: {v} m/s at {time} s"
                    );
                }
            }
            // behind the robot nearly all the walk: all but the turn and the
            // pass after it
            let share = behind as f64 / keys.len() as f64;
            assert!(share > 0.85, "{t:?}: behind in {share:.2} of the keys");
            // and behind again at the end, 1.8 m back
            let &(time, at, _) = keys.last().unwrap();
            let (_, _, p, r) = ep.pose_at(time);
            let fwd = (r * Vec3::X).truncate().normalize();
            let d = at - p.truncate();
            assert!((d.dot(fwd) + OPERATOR_BEHIND_M).abs() < 0.2, "{t:?}: {d}");
        }
    }
}
