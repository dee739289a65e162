//! Times the G-buffer of each camera at a resolution divisor, on the ray
//! caster, on wgpu (lavapipe here) and on the CPU rasterizer, and reports
//! their agreement with the ray caster.
//! `cargo run --release -p kennel-render --example gbuffer_bench -- [DIVISOR] [SCENE]`

use glam::Affine3A;
use kennel_render::gbuffer::{CameraRays, GBuffer};
use kennel_render::gpu::GpuRasterizer;
use kennel_render::pal::PalRenderer;
use kennel_render::pinhole::PinholeModel;
use kennel_render::pinhole_rays;
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};
use std::time::Instant;

mod common;

/// The `kennel` binary's allocator, so the figures are the pipeline's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
use common::{arg, bench_poses, median};

fn main() {
    let divisor: u32 = arg(1, "divisor", 1);
    let scene_type: SceneType = arg(2, "scene type", SceneType::UrbanStreet);
    let gpu = GpuRasterizer::new().expect("wgpu adapter");
    println!("adapter: {}", gpu.adapter());
    let scene = Scene::generate(scene_type, Lighting::Day, 3).unwrap();
    println!(
        "{scene_type:?}: {} static triangles",
        scene.mesh.triangles.len()
    );
    let poses = bench_poses(&scene);
    let (pal_pose, cam_pose) = (poses.pal, poses.camera);
    let pal = PalRenderer::new(divisor);
    let cams: Vec<(&str, CameraRays, Affine3A)> = vec![
        ("PAL panorama", pal.pano_rays.clone(), pal_pose),
        (
            "thermal",
            pinhole_rays(&PinholeModel::thermal(divisor)),
            cam_pose,
        ),
        (
            "polar",
            pinhole_rays(&PinholeModel::polar(divisor)),
            cam_pose,
        ),
    ];
    let (mut total_cpu, mut total_gpu, mut total_raster) = (0.0, 0.0, 0.0);
    let raster = kennel_render::raster::CpuRasterizer::default();
    for (name, rays, pose) in &cams {
        let cam = gpu.camera(rays, kennel_render::GPU_OVERSAMPLE);
        let rcam = raster.camera(rays, kennel_render::GPU_OVERSAMPLE);
        let mut t_cpu = Vec::new();
        let mut t_gpu = Vec::new();
        let mut t_raster = Vec::new();
        let (mut g, mut c, mut r) = (None, None, None);
        for k in 0..4 {
            let world = WorldAt::new(&scene, 4.0 + k as f64 * 0.1);
            let t = Instant::now();
            g = Some(gpu.gbuffer(&cam, &world, pose, rays).0);
            t_gpu.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            r = Some(raster.gbuffer(&rcam, &world, pose, rays).0);
            t_raster.push(t.elapsed().as_secs_f64() * 1e3);
            if std::env::var_os("GPU_ONLY").is_some() && k > 0 {
                t_cpu.push(f64::NAN);
                continue;
            }
            let t = Instant::now();
            c = Some(GBuffer::render(&world, pose, rays));
            t_cpu.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let (g, c, r) = (g.unwrap(), c.unwrap(), r.unwrap());
        let agreement = |g: &GBuffer| {
            g.samples
                .iter()
                .zip(&c.samples)
                .filter(|(a, b)| {
                    a.is_invalid()
                        || (a.surface == b.surface
                            && (a.surface.is_none()
                                || (a.range_m - b.range_m).abs() < 1e-4 * a.range_m))
                })
                .count() as f64
                / g.samples.len() as f64
        };
        let (same, same_raster) = (agreement(&g), agreement(&r));
        let cpu_rays = cam.last_cpu_rays.load(std::sync::atomic::Ordering::Relaxed);
        // the first run of each uploads the scene and warms the driver
        let (mc, mg) = (median(t_cpu[1..].to_vec()), median(t_gpu[1..].to_vec()));
        let mr = median(t_raster[1..].to_vec());
        total_cpu += mc;
        total_gpu += mg;
        total_raster += mr;
        println!(
            "{name}: {} rays, {} views / {} texels; ray caster {mc:.0} ms, wgpu {mg:.0} ms ({:.2}x); same hit {same:.5}; {:.3} of the rays cast on the CPU",
            rays.dirs.len(),
            cam.plan.views.len(),
            cam.plan.texels(),
            mc / mg,
            cpu_rays as f64 / rays.dirs.len() as f64
        );
        println!(
            "  CPU raster {mr:.0} ms ({:.2}x the ray caster), same hit {same_raster:.5}",
            mc / mr
        );
    }
    println!(
        "all three: ray caster {total_cpu:.0} ms, wgpu {total_gpu:.0} ms ({:.2}x), CPU raster {total_raster:.0} ms ({:.2}x)",
        total_cpu / total_gpu,
        total_cpu / total_raster
    );
}
