//! Times each sensor of one frame at a resolution divisor, phase by phase
//! (G-buffer, shadows and lamp light, anti-aliasing, shading and encoding), on the ray caster or on
//! wgpu (lavapipe on a CPU machine), and the LiDAR sweep.
//! `cargo run --release -p kennel-render --example sensor_bench -- [DIVISOR] [SCENE] [raster|raycast|wgpu] [day|night]`

use glam::Affine3A;
use kennel_render::lidar::ScanPattern;
use kennel_render::{polar, thermal, Camera, SensorSuite};
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};
use std::time::Instant;

const RUNS: usize = 5;

mod common;

/// The `kennel` binary's allocator, so the figures are the pipeline's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
use common::{arg, bench_poses, median, process_counters};

/// Milliseconds of `f`, and its result.
fn timed<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let t = Instant::now();
    let out = f();
    (t.elapsed().as_secs_f64() * 1e3, out)
}

fn main() {
    let divisor: u32 = arg(1, "divisor", 1);
    let scene_type: SceneType = arg(2, "scene type", SceneType::UrbanStreet);
    let renderer = arg(3, "renderer", "raster".to_string());
    let lighting = match arg(4, "lighting", "day".to_string()).as_str() {
        "night" => Lighting::Night,
        _ => Lighting::Day,
    };
    let mut suite = SensorSuite::new(divisor, ScanPattern::Synthetic);
    match renderer.as_str() {
        "wgpu" => println!("adapter: {}", suite.use_wgpu().expect("wgpu adapter")),
        "raycast" => {}
        _ => suite.use_cpu_raster(),
    }
    let scene = Scene::generate(scene_type, lighting, 3).unwrap();
    let poses = bench_poses(&scene);
    let (pal_pose, cam_pose) = (poses.pal, poses.camera);
    let lidar_pose = poses.lidar;
    // phase name -> per-run milliseconds
    let mut phases: Vec<(String, Vec<f64>)> = Vec::new();
    let mut record = |name: String, ms: f64| match phases.iter_mut().find(|p| p.0 == name) {
        Some(p) => p.1.push(ms),
        None => phases.push((name, vec![ms])),
    };
    let t = Instant::now();
    let maps = scene
        .lamp_depth_maps_with(
            suite.lamp_face(),
            kennel_render::lamp_raster::lamp_depth_maps,
        )
        .len();
    println!(
        "{maps} lamp shadow maps of {} texels a side: {:.0} ms",
        suite.lamp_face(),
        t.elapsed().as_secs_f64() * 1e3
    );
    let mut edge_fraction: Vec<(&str, f64)> = Vec::new();
    for k in 0..=RUNS {
        let world = WorldAt::new(&scene, 4.0 + k as f64 * 0.1);
        let before = process_counters();
        let mut run: Vec<(String, f64)> = Vec::new();
        let mut gbuffer =
            |name: &'static str, c: Camera, pose: &Affine3A, run: &mut Vec<(String, f64)>| {
                let (g, aa, t) = suite.camera_gbuffer(c, &world, pose);
                run.extend([
                    (format!("{name} g-buffer"), t.gbuffer_ms),
                    (format!("{name} shadows"), t.shadows_ms),
                    (format!("{name} anti-aliasing"), t.antialias_ms),
                ]);
                edge_fraction.push((name, aa.edge_pixels() as f64 / g.samples.len() as f64));
                (g, aa)
            };
        let (pg, pa) = gbuffer("pal", Camera::Pal, &pal_pose, &mut run);
        run.push((
            "pal shading".into(),
            timed(|| suite.pal.images(&world, pg, &pa, 1)).0,
        ));
        let (tg, ta) = gbuffer("thermal", Camera::Thermal, &cam_pose, &mut run);
        let radiance = kennel_render::planck::RadianceTable::default();
        run.push((
            "thermal shading".into(),
            timed(|| thermal::thermal_images(&radiance, &world.lighting, &tg, &ta, 7, 2)).0,
        ));
        let (og, oa) = gbuffer("polar", Camera::Polar, &cam_pose, &mut run);
        let cam_from_world = cam_pose.inverse();
        run.push((
            "polar shading".into(),
            timed(|| {
                polar::polar_mosaic(
                    &world.lighting,
                    &og.samples,
                    &oa,
                    og.origin_world_m,
                    &cam_from_world,
                    og.width,
                    3,
                )
            })
            .0,
        ));
        let (ms, pts) =
            timed(|| suite.scan_lidar(&scene, k as u64, 4.0 + k as f64 * 0.1, &|_| lidar_pose, 5));
        run.push(("lidar".into(), ms));
        let after = process_counters();
        println!(
            "run {k}: {} minor page faults, CPU {:.2} s user, {:.2} s system",
            after.0 - before.0,
            after.1 - before.1,
            after.2 - before.2
        );
        if k == 0 {
            for (cam, f) in &edge_fraction {
                println!("{cam}: {:.2} % of the pixels supersampled", f * 100.0);
            }
            println!(
                "{scene_type:?} {lighting:?}, divisor {divisor}, {} LiDAR points; first run (warm-up) not counted",
                pts.len()
            );
            continue;
        }
        for (name, ms) in run {
            record(name, ms);
        }
    }
    let mut total = 0.0;
    for (name, v) in &phases {
        let m = median(v.clone());
        total += m;
        println!("{name:>18}: {m:8.1} ms");
    }
    println!("{:>18}: {total:8.1} ms (sum of the medians)", "all sensors");
}
