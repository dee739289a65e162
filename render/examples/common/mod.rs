//! What the render benchmarks share: their positional arguments, the rig's
//! poses at a fixed point of a scene's route, and the median.

// each example uses part of it
#![allow(dead_code)]

use glam::{Affine3A, Quat, Vec3};
use kennel_scenes::Scene;
use std::fmt::Debug;
use std::str::FromStr;

/// Positional argument `i` (1 = the first) parsed, `default` when absent;
/// exits with the argument's `name` when it does not parse.
pub fn arg<T: FromStr>(i: usize, name: &str, default: T) -> T
where
    T::Err: Debug,
{
    match std::env::args().nth(i) {
        None => default,
        Some(a) => a
            .parse()
            .unwrap_or_else(|e| panic!("argument {i} ({name}) {a:?}: {e:?}")),
    }
}

/// The sensors' poses a third of the way along the route, facing yaw 0.4 rad.
#[derive(Clone, Copy, Debug)]
pub struct BenchPoses {
    /// The PAL (OCam frame: optical axis up), 0.75 m above the ground.
    pub pal: Affine3A,
    /// The forward cameras (x right, y down, z forward), 0.5 m above the ground.
    pub camera: Affine3A,
    /// The LiDAR, 0.45 m above the ground.
    pub lidar: Affine3A,
}

pub fn bench_poses(scene: &Scene) -> BenchPoses {
    let p = scene.corridor_point_m(-7.5);
    let ground = scene.terrain_height_m(p.x, p.y);
    let yaw = Quat::from_rotation_z(0.4);
    let forward = yaw * Quat::from_mat3(&glam::Mat3::from_cols(Vec3::NEG_Y, Vec3::NEG_Z, Vec3::X));
    BenchPoses {
        pal: Affine3A::from_rotation_translation(yaw, Vec3::new(p.x, p.y, ground + 0.75)),
        camera: Affine3A::from_rotation_translation(forward, Vec3::new(p.x, p.y, ground + 0.5)),
        lidar: Affine3A::from_translation(Vec3::new(p.x, p.y, ground + 0.45)),
    }
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The process's counters so far (Linux, /proc/self/stat; zeros elsewhere):
/// minor page faults (with transparent huge pages one may zero 2 MiB), and
/// user and system CPU seconds.
pub fn process_counters() -> (u64, f64, f64) {
    let fields: Vec<u64> = std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            // the command name (field 2) may hold spaces: count after its ')'
            let rest = &s[s.rfind(')')? + 2..];
            Some(rest.split(' ').map(|f| f.parse().unwrap_or(0)).collect())
        })
        .unwrap_or_default();
    let get = |field: usize| fields.get(field - 3).copied().unwrap_or(0);
    // utime and stime are in clock ticks of 1/100 s on Linux
    (get(10), get(14) as f64 / 100.0, get(15) as f64 / 100.0)
}
