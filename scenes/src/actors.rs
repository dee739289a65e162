//! Moving actors: pedestrians, cars, cyclists and the operator who follows the
//! robot. Each has a mesh in its own frame (base at the origin, facing +x; a
//! few walking poses for people) and a trajectory, so the scene can answer
//! "the world at time t" (see [`crate::world::WorldAt`]).

use crate::bvh::TriangleBvh;
use crate::class::Class;
use crate::mesh::Mesh;
use crate::objects;
use glam::{Affine3A, Quat, Vec2, Vec3};

/// Where an actor is over time: world position of its base and its yaw.
#[derive(Clone, Debug, PartialEq)]
pub enum Trajectory {
    /// Walks back and forth between `a` and `b` (x, y) at `speed_mps`; the base
    /// height is the terrain under it plus `z_offset_m`.
    PingPong {
        a: Vec2,
        b: Vec2,
        speed_mps: f32,
        phase_s: f32,
        z_offset_m: f32,
    },
    /// Drives along +dir from `start` at `speed_mps`, wrapping after `span_m`.
    Loop {
        start: Vec2,
        dir: Vec2,
        speed_mps: f32,
        span_m: f32,
        z_offset_m: f32,
    },
    /// Keyframes (t_s, base position, yaw), linearly interpolated, clamped at the ends.
    Keys(Vec<(f64, Vec3, f32)>),
}

/// Distance (m) from `p` to the segment a-b.
fn to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let u = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    p.distance(a + ab * u)
}

impl Trajectory {
    /// The ground path it follows (x, y), as segments.
    pub fn path_segments_m(&self) -> Vec<(Vec2, Vec2)> {
        match self {
            Trajectory::PingPong { a, b, .. } => vec![(*a, *b)],
            Trajectory::Loop {
                start, dir, span_m, ..
            } => vec![(*start, *start + *dir * *span_m)],
            Trajectory::Keys(keys) => keys
                .windows(2)
                .map(|w| (w[0].1.truncate(), w[1].1.truncate()))
                .collect(),
        }
    }

    /// Distance (m) from the ground point `p` to its path.
    pub fn distance_to_path_m(&self, p: Vec2) -> f32 {
        self.path_segments_m()
            .into_iter()
            .map(|(a, b)| to_segment(p, a, b))
            .fold(f32::MAX, f32::min)
    }

    /// (x, y, z offset or absolute z, yaw, distance walked) at `t_s`; z is absolute for keys.
    fn raw_at(&self, t_s: f64) -> (Vec2, Option<f32>, f32, f32, f32) {
        match self {
            Trajectory::PingPong {
                a,
                b,
                speed_mps,
                phase_s,
                z_offset_m,
            } => {
                let len = a.distance(*b).max(1e-3);
                let s = (*speed_mps as f64 * (t_s + *phase_s as f64)).rem_euclid(2.0 * len as f64)
                    as f32;
                let (u, dir) = if s < len {
                    (s / len, *b - *a)
                } else {
                    (2.0 - s / len, *a - *b)
                };
                (a.lerp(*b, u), None, *z_offset_m, dir.y.atan2(dir.x), s)
            }
            Trajectory::Loop {
                start,
                dir,
                speed_mps,
                span_m,
                z_offset_m,
            } => {
                let s = (*speed_mps as f64 * t_s).rem_euclid(*span_m as f64) as f32;
                (*start + *dir * s, None, *z_offset_m, dir.y.atan2(dir.x), s)
            }
            Trajectory::Keys(keys) => {
                let i = keys.partition_point(|k| k.0 <= t_s);
                let (p, yaw) = if i == 0 {
                    (keys[0].1, keys[0].2)
                } else if i >= keys.len() {
                    let k = keys[keys.len() - 1];
                    (k.1, k.2)
                } else {
                    let (k0, k1) = (keys[i - 1], keys[i]);
                    let f = ((t_s - k0.0) / (k1.0 - k0.0).max(1e-9)) as f32;
                    let dyaw = (k1.2 - k0.2 + std::f32::consts::PI)
                        .rem_euclid(std::f32::consts::TAU)
                        - std::f32::consts::PI;
                    (k0.1.lerp(k1.1, f), k0.2 + dyaw * f)
                };
                // distance walked, for the walking pose: from the path length so far
                let walked: f32 = keys
                    .windows(2)
                    .take_while(|w| w[1].0 <= t_s)
                    .map(|w| w[0].1.truncate().distance(w[1].1.truncate()))
                    .sum();
                (p.truncate(), Some(p.z), 0.0, yaw, walked)
            }
        }
    }
}

/// A moving actor.
#[derive(Clone, Debug)]
pub struct Actor {
    /// What it is, e.g. "pedestrian", "car", "cyclist", "operator".
    pub kind: &'static str,
    /// Poses of its mesh (one for rigid actors, four walking poses for people).
    pub poses: Vec<(Mesh, TriangleBvh)>,
    /// Distance covered per walking cycle (m); selects the pose.
    pub stride_m: f32,
    /// Radius of a sphere around the local origin containing every pose (m).
    pub radius_m: f32,
    pub trajectory: Trajectory,
    /// Its lights (headlights and tail lights at night), in its own frame.
    pub lights: Vec<crate::lighting::PointLight>,
}

impl Actor {
    /// Half its width (m) across its direction of travel (its local x):
    /// the largest |y| of its poses.
    pub fn half_width_m(&self) -> f32 {
        self.poses
            .iter()
            .flat_map(|(mesh, _)| mesh.vertices_m.iter().map(|v| v.y.abs()))
            .fold(0.0, f32::max)
    }

    /// Its height (m) above the ground it moves on: the largest z of its
    /// poses (their frame's origin is on the ground).
    pub fn height_m(&self) -> f32 {
        self.poses
            .iter()
            .flat_map(|(mesh, _)| mesh.vertices_m.iter().map(|v| v.z))
            .fold(0.0, f32::max)
    }

    fn new(kind: &'static str, meshes: Vec<Mesh>, stride_m: f32, trajectory: Trajectory) -> Actor {
        let radius_m = meshes
            .iter()
            .flat_map(|m| m.vertices_m.iter())
            .map(|v| v.length())
            .fold(0.0, f32::max);
        let poses = meshes
            .into_iter()
            .map(|m| {
                let tris: Vec<[Vec3; 3]> =
                    (0..m.triangles.len()).map(|i| m.triangle_m(i)).collect();
                let bvh = TriangleBvh::build(&tris);
                (m, bvh)
            })
            .collect();
        Actor {
            kind,
            poses,
            stride_m,
            radius_m,
            trajectory,
            lights: Vec::new(),
        }
    }

    /// The actor with these lights (its own frame).
    pub fn with_lights(mut self, lights: Vec<crate::lighting::PointLight>) -> Actor {
        self.lights = lights;
        self
    }

    /// world_from_actor and the pose index at `t_s`; `terrain` gives the ground height at (x, y).
    pub fn placement(&self, t_s: f64, terrain: &dyn Fn(f32, f32) -> f32) -> (Affine3A, usize) {
        let (xy, z_abs, z_off, yaw, walked) = self.trajectory.raw_at(t_s);
        let z = z_abs.unwrap_or_else(|| terrain(xy.x, xy.y) + z_off);
        let pose = if self.poses.len() > 1 {
            ((walked / self.stride_m).rem_euclid(1.0) * self.poses.len() as f32) as usize
                % self.poses.len()
        } else {
            0
        };
        (
            Affine3A::from_rotation_translation(
                Quat::from_rotation_z(yaw),
                Vec3::new(xy.x, xy.y, z),
            ),
            pose,
        )
    }
}

fn walking_meshes(instance: u16, rider_on_bicycle: bool, height_m: f32) -> Vec<Mesh> {
    (0..4)
        .map(|k| {
            let mut m = Mesh::default();
            objects::pedestrian(&mut m, Vec3::ZERO, 0.0, k as f32 / 4.0, height_m, instance);
            if rider_on_bicycle {
                for s in &mut m.surfaces {
                    s.class = Class::Bicycle;
                }
            }
            m
        })
        .collect()
}

/// A pedestrian of height `height_m` walking between two points.
pub fn walking_pedestrian(
    instance: u16,
    a: Vec2,
    b: Vec2,
    speed_mps: f32,
    phase_s: f32,
    z_offset_m: f32,
    height_m: f32,
) -> Actor {
    Actor::new(
        "pedestrian",
        walking_meshes(instance, false, height_m),
        1.4,
        Trajectory::PingPong {
            a,
            b,
            speed_mps,
            phase_s,
            z_offset_m,
        },
    )
}

/// A car driving along a lane, wrapping around the scene.
pub fn driving_car(
    instance: u16,
    start: Vec2,
    dir: Vec2,
    speed_mps: f32,
    span_m: f32,
    size: objects::CarSize,
) -> Actor {
    let mut m = Mesh::default();
    objects::running_car(&mut m, Vec3::ZERO, 0.0, size, instance);
    Actor::new(
        "car",
        vec![m],
        1.0,
        Trajectory::Loop {
            start,
            dir,
            speed_mps,
            span_m,
            z_offset_m: 0.0,
        },
    )
}

/// A car's braking and (from a standstill) pulling away when it parks
/// (m/s^2: gentle, a third of a g).
const PARKING_ACCEL_MPS2: f32 = 2.5;

/// A car that drives along its lane from `lane_start` (standing there until
/// `delay_s`, then pulling away; at speed from the start without a delay,
/// as one entering the scene) and parks in `spot`: the lane up to 6 m
/// before the spot, then an S-curve into it, its heading the path's, braking
/// at [`PARKING_ACCEL_MPS2`] to stop in the spot, where it stays (engine
/// still warm, lights left on). Keyed every 0.1 s. (Its
/// keys were five: the speed jumped from 6 to 3 m/s and from 3 to 0 between
/// two frames, and it slid sideways into the spot.)
pub fn parking_car(
    instance: u16,
    lane_start: Vec2,
    spot: Vec2,
    speed_mps: f32,
    delay_s: f32,
    size: objects::CarSize,
) -> Actor {
    let mut m = Mesh::default();
    objects::running_car(&mut m, Vec3::ZERO, 0.0, size, instance);
    let approach = Vec2::new(spot.x - 6.0, lane_start.y);
    // the path by arc length: the lane, then a Hermite S-curve (both ends
    // along +x) sampled finely
    let curve = |u: f32| {
        let (h00, h10) = (
            2.0 * u.powi(3) - 3.0 * u * u + 1.0,
            u.powi(3) - 2.0 * u * u + u,
        );
        let (h01, h11) = (-2.0 * u.powi(3) + 3.0 * u * u, u.powi(3) - u * u);
        let t = Vec2::new(6.0, 0.0);
        approach * h00 + t * h10 + spot * h01 + t * h11
    };
    let mut path: Vec<(f32, Vec2)> =
        vec![(0.0, lane_start), (lane_start.distance(approach), approach)];
    for k in 1..=200 {
        let (s0, p0) = *path.last().unwrap();
        let p = curve(k as f32 / 200.0);
        path.push((s0 + p0.distance(p), p));
    }
    let total = path.last().unwrap().0;
    let at = |s: f32| {
        let k = path.partition_point(|q| q.0 <= s).clamp(1, path.len() - 1);
        let ((s0, a), (s1, b)) = (path[k - 1], path[k]);
        let f = ((s - s0) / (s1 - s0).max(1e-6)).clamp(0.0, 1.0);
        (a.lerp(b, f), (b - a).normalize_or(Vec2::X))
    };
    // distance along the path at time t after the delay: from rest (with a
    // delay) or at speed, cruising, braking to stop at its end
    let (v, a) = (speed_mps, PARKING_ACCEL_MPS2);
    let from_rest = delay_s > 0.0;
    let (t_up, s_up) = if from_rest {
        (v / a, 0.5 * v * v / a)
    } else {
        (0.0, 0.0)
    };
    let s_brake = 0.5 * v * v / a;
    let t_cruise = ((total - s_up - s_brake) / v).max(0.0);
    let t_stop = t_up + t_cruise + v / a;
    let along = |t: f32| {
        let t = t.clamp(0.0, t_stop);
        if t < t_up {
            0.5 * a * t * t
        } else if t < t_up + t_cruise {
            s_up + v * (t - t_up)
        } else {
            let tb = t - t_up - t_cruise;
            (s_up + v * t_cruise + v * tb - 0.5 * a * tb * tb).min(total)
        }
    };
    let mut keys = Vec::new();
    if from_rest {
        keys.push((0.0, lane_start.extend(0.0), 0.0));
    }
    let n = (t_stop / 0.1).ceil() as usize;
    for k in 0..=n {
        let t = (k as f32 * 0.1).min(t_stop);
        let (p, dir) = at(along(t));
        keys.push((delay_s as f64 + t as f64, p.extend(0.0), dir.y.atan2(dir.x)));
    }
    Actor::new("car", vec![m], 1.0, Trajectory::Keys(keys))
}

/// A cyclist (bicycle and rider, both labelled bicycle as in nuScenes) riding a lane.
pub fn cyclist(
    instance: u16,
    a: Vec2,
    b: Vec2,
    speed_mps: f32,
    phase_s: f32,
    z_offset_m: f32,
) -> Actor {
    let meshes = walking_meshes(instance, true, objects::PEDESTRIAN_HEIGHT_M)
        .into_iter()
        .map(|mut rider| {
            // seat the rider: lift and shorten by moving the figure up over the frame
            for v in &mut rider.vertices_m {
                v.z = v.z * 0.55 + 0.55;
            }
            let mut m = Mesh::default();
            objects::bicycle(&mut m, Vec3::ZERO, 0.0, instance);
            m.append(&rider);
            m
        })
        .collect();
    Actor::new(
        "cyclist",
        meshes,
        2.1,
        Trajectory::PingPong {
            a,
            b,
            speed_mps,
            phase_s,
            z_offset_m,
        },
    )
}

/// The data-collection operator: walks behind the robot along `keys`.
pub fn operator(instance: u16, keys: Vec<(f64, Vec3, f32)>) -> Actor {
    Actor::new(
        "operator",
        walking_meshes(instance, false, objects::PEDESTRIAN_HEIGHT_M),
        1.4,
        Trajectory::Keys(keys),
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_distance_to_a_path_is_to_its_nearest_segment() {
        let (a, b) = (Vec2::ZERO, Vec2::new(10.0, 0.0));
        assert_eq!(to_segment(Vec2::new(5.0, 2.0), a, b), 2.0);
        assert_eq!(to_segment(Vec2::new(-3.0, 4.0), a, b), 5.0);
        assert_eq!(to_segment(Vec2::new(13.0, 0.0), a, b), 3.0);
        let keys = Trajectory::Keys(vec![
            (0.0, Vec3::ZERO, 0.0),
            (1.0, Vec3::new(10.0, 0.0, 0.0), 0.0),
            (2.0, Vec3::new(10.0, 10.0, 0.0), 0.0),
        ]);
        assert_eq!(keys.path_segments_m().len(), 2);
        assert_eq!(keys.distance_to_path_m(Vec2::new(12.0, 6.0)), 2.0);
        let looped = Trajectory::Loop {
            start: Vec2::new(-5.0, 1.0),
            dir: Vec2::X,
            speed_mps: 1.0,
            span_m: 10.0,
            z_offset_m: 0.0,
        };
        assert_eq!(looped.distance_to_path_m(Vec2::new(0.0, 4.0)), 3.0);
    }

    use super::*;

    #[test]
    fn ping_pong_turns_at_the_ends_and_walks_at_speed() {
        let a = walking_pedestrian(
            1,
            Vec2::ZERO,
            Vec2::new(10.0, 0.0),
            1.25,
            0.0,
            0.0,
            objects::PEDESTRIAN_HEIGHT_M,
        );
        let flat = |_: f32, _: f32| 0.0;
        let x = |t: f64| a.placement(t, &flat).0.translation.x;
        assert!((x(4.0) - 5.0).abs() < 1e-4);
        assert!((x(8.0) - 10.0).abs() < 1e-4);
        assert!((x(12.0) - 5.0).abs() < 1e-4);
        // facing back on the way home
        let fwd = a.placement(12.0, &flat).0.transform_vector3(Vec3::X);
        assert!(fwd.x < -0.99);
        // poses cycle with the distance walked
        let poses: Vec<usize> = (0..8)
            .map(|k| a.placement(k as f64 * 0.28, &flat).1)
            .collect();
        assert!(
            poses
                .iter()
                .collect::<std::collections::BTreeSet<_>>()
                .len()
                == 4,
            "{poses:?}"
        );
    }

    #[test]
    fn the_parking_car_drives_then_stays_in_its_spot() {
        let c = parking_car(
            3,
            Vec2::new(-48.0, -1.6),
            Vec2::new(30.0, -2.9),
            6.0,
            2.0,
            objects::CarSize::MODEL,
        );
        let flat = |_: f32, _: f32| 0.0;
        let pos = |t: f64| Vec3::from(c.placement(t, &flat).0.translation);
        assert_eq!(pos(1.0), Vec3::new(-48.0, -1.6, 0.0));
        // pulling away at 2.5 m/s^2: 7.2 m to reach 6 m/s, then at speed
        assert!(
            pos(5.0).x > -48.0 + 10.0 && (pos(5.0).y + 1.6).abs() < 1e-5,
            "{}",
            pos(5.0)
        );
        let parked = pos(30.0);
        assert!(
            (parked - Vec3::new(30.0, -2.9, 0.0)).length() < 1e-3,
            "{parked}"
        );
        assert_eq!(pos(39.0), parked);
        // no jump in speed (2.5 m/s^2: 0.25 m/s a frame, and the keys'
        // interpolation), heading along the motion (no sliding sideways)
        let Trajectory::Keys(keys) = &c.trajectory else {
            panic!("keys");
        };
        let speeds: Vec<f32> = keys
            .windows(2)
            .filter(|w| w[1].0 > w[0].0 + 1e-6)
            .map(|w| (w[1].1 - w[0].1).length() / (w[1].0 - w[0].0) as f32)
            .collect();
        for w in speeds.windows(2).skip(1) {
            assert!((w[1] - w[0]).abs() < 0.35, "{speeds:?}");
        }
        for w in keys.windows(2) {
            let d = (w[1].1 - w[0].1).truncate();
            if d.length() > 0.05 {
                let slip = (d.y.atan2(d.x) - w[1].2).abs();
                assert!(
                    slip.to_degrees() < 5.0,
                    "slip {} deg at {} s",
                    slip.to_degrees(),
                    w[1].0
                );
            }
        }
    }

    #[test]
    fn keys_interpolate_and_clamp() {
        let o = operator(
            2,
            vec![
                (0.0, Vec3::new(0.0, 0.0, 0.5), 0.0),
                (1.0, Vec3::new(1.0, 0.0, 0.7), 0.0),
            ],
        );
        let ground = |_: f32, _: f32| 99.0; // ignored: keys carry z
        let (p, _) = o.placement(0.5, &ground);
        assert!((Vec3::from(p.translation) - Vec3::new(0.5, 0.0, 0.6)).length() < 1e-6);
        assert_eq!(
            Vec3::from(o.placement(5.0, &ground).0.translation),
            Vec3::new(1.0, 0.0, 0.7)
        );
        assert!(o.radius_m > 1.6 && o.radius_m < 2.0);
    }
}
