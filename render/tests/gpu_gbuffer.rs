//! The wgpu G-buffer (on lavapipe or a GPU) and the CPU rasterizer's
//! against the ray caster: the same surfaces, ranges and normals except
//! within a texel of silhouettes.

use glam::{Affine3A, Quat, Vec3};
use kennel_render::gbuffer::{cast_sample, CameraRays, GBuffer};
use kennel_render::gpu::GpuRasterizer;
use kennel_render::pal::PalRenderer;
use kennel_render::pinhole::PinholeModel;
use kennel_render::pinhole_rays;
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};

/// Agreement of two G-buffers: the fraction of valid pixels that see the same
/// surface at the same range (within 1e-4 relative) with the same normal
/// (within 1e-3 rad).
fn agreement(a: &GBuffer, b: &GBuffer) -> f64 {
    let (mut same, mut n) = (0usize, 0usize);
    for (x, y) in a.samples.iter().zip(&b.samples) {
        if x.is_invalid() {
            assert!(y.is_invalid());
            continue;
        }
        n += 1;
        let agree = x.surface == y.surface
            && (x.surface.is_none()
                || ((x.range_m - y.range_m).abs() < 1e-4 * x.range_m
                    && x.normal_world.angle_between(y.normal_world) < 1e-3));
        same += agree as usize;
    }
    same as f64 / n as f64
}

fn check(
    gpu: &GpuRasterizer,
    world: &WorldAt,
    pose: &Affine3A,
    rays: &CameraRays,
    name: &str,
    oversample: f32,
) -> f64 {
    let cam = gpu.camera(rays, oversample);
    let (g, frame) = gpu.gbuffer(&cam, world, pose, rays);
    let c = GBuffer::render(world, pose, rays);
    let same = agreement(&g, &c);
    // the CPU rasterizer: the same views and the same exact hits
    let raster = kennel_render::raster::CpuRasterizer::default();
    let rcam = raster.camera(rays, oversample);
    let (r, _) = raster.gbuffer(&rcam, world, pose, rays);
    let same_raster = agreement(&r, &c);
    eprintln!("{name} x{oversample}: CPU raster same hit {same_raster:.6}");
    assert!(
        same_raster > 0.996,
        "{name} x{oversample} CPU raster: {same_raster}"
    );
    // the same bytes with one thread as with the pool
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let r1 = one.install(|| raster.gbuffer(&rcam, world, pose, rays).0);
    assert_eq!(
        r1.samples, r.samples,
        "{name}: thread count changed the CPU raster"
    );
    let hits = c.samples.iter().filter(|s| s.surface.is_some()).count();
    let cpu = cam.last_cpu_rays.load(std::sync::atomic::Ordering::Relaxed);
    eprintln!(
        "{name} x{oversample}: {} views, {} texels, {hits} hits of {}; same hit {same:.6}, {:.3} of the rays cast on the CPU",
        cam.plan.views.len(),
        cam.plan.texels(),
        rays.dirs.len(),
        cpu as f64 / rays.dirs.len() as f64
    );
    assert!(hits > rays.dirs.len() / 4, "{name}: the camera sees little");
    // measured at 1/8 and 1/4 resolution: 0.9968-0.9998 (the rest are rays near
    // silhouettes finer than a texel; the PAL's 8-view prism at 1/8 has 1.6
    // texels per ray); at full resolution 0.9996-0.9999
    assert!(same > 0.996, "{name} x{oversample}: {same}");
    // rays off the pixel centres (the anti-aliasing's sub-pixel rays),
    // resolved through the frame's views, against the ray caster
    let w = rays.width as usize;
    let origin = Vec3::from(pose.translation);
    let (mut through_views, mut cast) = (Vec::new(), Vec::new());
    for i in (0..rays.dirs.len() - w - 1).step_by(3) {
        let (Some(d), Some(right), Some(below)) =
            (rays.dirs[i], rays.dirs[i + 1], rays.dirs[i + w])
        else {
            continue;
        };
        let k = (i % 5) as f32 / 5.0 - 0.4;
        let sub = (d + (right - d) * k + (below - d) * (0.3 - k)).normalize();
        through_views.push(frame.sample(i, sub));
        cast.push(cast_sample(
            world,
            origin,
            pose.transform_vector3(sub).normalize(),
        ));
    }
    let as_gbuffer = |samples| GBuffer {
        width: 1,
        height: 1,
        origin_world_m: origin,
        samples,
    };
    let sub_same = agreement(&as_gbuffer(through_views), &as_gbuffer(cast));
    eprintln!("{name} x{oversample}: sub-pixel rays, same hit {sub_same:.6}");
    // measured at 1/8 resolution: 0.9945-0.9987, by the sub-pixel rays' rule
    // (the 2 x 2 cells where nine texels see three or more triangles; the
    // pixel rays' stricter rule gave 0.9973-0.9998)
    assert!(
        sub_same > 0.993,
        "{name} x{oversample} sub-pixel rays: {sub_same}"
    );
    same
}

#[test]
fn the_gpu_gbuffer_matches_the_ray_caster() {
    let gpu = GpuRasterizer::new().expect("a wgpu adapter (lavapipe: mesa-vulkan-drivers)");
    eprintln!("adapter: {}", gpu.adapter());
    for (t, lighting, seed) in [
        (SceneType::UrbanStreet, Lighting::Day, 3),
        (SceneType::Forest, Lighting::Night, 5),
    ] {
        let scene = Scene::generate(t, lighting, seed).unwrap();
        let world = WorldAt::new(&scene, 4.0);
        let p = scene.corridor_point_m(-7.5);
        let ground = scene.terrain_height_m(p.x, p.y);
        // the PAL looks up (its z), the pinholes forward (+x of the robot)
        let pal_pose = Affine3A::from_rotation_translation(
            Quat::from_rotation_z(0.4),
            Vec3::new(p.x, p.y, ground + 0.75),
        );
        let pal = PalRenderer::new(8);
        // denser views leave fewer rays near an edge
        let same: Vec<f64> = [1.0, 4.0]
            .iter()
            .map(|&o| {
                check(
                    &gpu,
                    &world,
                    &pal_pose,
                    &pal.pano_rays,
                    &format!("{t:?} PAL"),
                    o,
                )
            })
            .collect();
        // (within five of the 40,960 rays: in the forest at 1/8 the 8-view
        // prism gave 0.999683 at x1 and 0.999585 at x4)
        let rays_n = pal.pano_rays.dirs.len() as f64;
        assert!(same[1] >= same[0] - 5.0 / rays_n, "{same:?}");
        let look_forward = Quat::from_rotation_z(0.4)
            * Quat::from_mat3(&glam::Mat3::from_cols(Vec3::NEG_Y, Vec3::NEG_Z, Vec3::X));
        let cam_pose =
            Affine3A::from_rotation_translation(look_forward, Vec3::new(p.x, p.y, ground + 0.5));
        for (m, name) in [
            (PinholeModel::thermal(4), "thermal"),
            (PinholeModel::polar(4), "polar"),
        ] {
            check(
                &gpu,
                &world,
                &cam_pose,
                &pinhole_rays(&m),
                &format!("{t:?} {name}"),
                1.0,
            );
        }
    }
}
