//! Sub-pixel rays at edge pixels resolved through the rasterized views,
//! against the ray caster: the fraction that see the same surface.
//! `cargo run --release -p kennel-render --example aa_agreement -- [DIVISOR]`

use glam::Vec3;
use kennel_render::gbuffer::cast_sample;
use kennel_render::pal::PalRenderer;
use kennel_render::raster::CpuRasterizer;
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};

mod common;
use common::{arg, bench_poses};

fn main() {
    let divisor: u32 = arg(1, "divisor", 2);
    let pal = PalRenderer::new(divisor);
    let rays = &pal.pano_rays;
    let raster = CpuRasterizer::default();
    let cam = raster.camera(rays, 1.0);
    for t in [SceneType::UrbanStreet, SceneType::Campus, SceneType::Forest] {
        let scene = Scene::generate(t, Lighting::Day, 3).unwrap();
        let world = WorldAt::new(&scene, 4.0);
        let pose = bench_poses(&scene).pal;
        let (g, frame) = raster.gbuffer(&cam, &world, &pose, rays);
        let (w, origin) = (rays.width as usize, Vec3::from(pose.translation));
        let (mut n, mut same) = (0usize, 0usize);
        for i in 0..rays.dirs.len() - w - 1 {
            let s = &g.samples;
            if s[i].surface == s[i + 1].surface && s[i].surface == s[i + w].surface {
                continue;
            }
            let (Some(d), Some(right), Some(below)) =
                (rays.dirs[i], rays.dirs[i + 1], rays.dirs[i + w])
            else {
                continue;
            };
            for (kx, ky) in [(0.0, -0.35), (0.3, 0.175), (-0.3, 0.175)] {
                let sub = (d + (right - d) * kx + (below - d) * ky).normalize();
                let a = frame.sample(i, sub);
                let b = cast_sample(&world, origin, pose.transform_vector3(sub).normalize());
                n += 1;
                same += usize::from(
                    a.surface == b.surface
                        && (a.surface.is_none()
                            || (a.range_m - b.range_m).abs() < 1e-3 * b.range_m),
                );
            }
        }
        println!(
            "{t:?} 1/{divisor}: {n} sub-pixel rays at edge pixels, same surface and range {:.5}",
            same as f64 / n as f64
        );
    }
}
