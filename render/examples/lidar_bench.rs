//! The LiDAR sweep alone: one full-rate MID-360 frame (20,000 rays, motion
//! and noise as generated) against a scene, repeated; prints the median
//! milliseconds (first frame not counted) and the returns of the last frame.
//! `cargo run --release -p kennel-render --example lidar_bench -- [SCENE] [FRAMES]`

use kennel_render::lidar::ScanPattern;
use kennel_render::SensorSuite;
use kennel_scenes::{Lighting, Scene, SceneType};
use std::time::Instant;
mod common;

/// The `kennel` binary's allocator, so the figures are the pipeline's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
use common::{arg, bench_poses, median};

fn main() {
    let st: SceneType = arg(1, "scene type", SceneType::Forest);
    let n: usize = arg(2, "frames", 40);
    let suite = SensorSuite::new(1, ScanPattern::Synthetic);
    let scene = Scene::generate(st, Lighting::Day, 3).unwrap();
    let pose = bench_poses(&scene).lidar;
    let mut ms = Vec::new();
    let mut pts = 0;
    for k in 0..n {
        let t = Instant::now();
        pts = suite
            .scan_lidar(&scene, k as u64, 4.0 + k as f64 * 0.1, &|_| pose, 5)
            .len();
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "{st:?}: {pts} returns, median {:.2} ms per frame over {} frames, {} static triangles",
        median(ms[1..].to_vec()),
        n - 1,
        scene.mesh.triangles.len()
    );
}
