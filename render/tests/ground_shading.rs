//! The ground of the scenes with relief is shaded smooth: the normals of
//! neighbouring ground pixels turn by small steps, not at the 2 m tiles'
//! triangle edges, and the CPU rasterizer's G-buffer has the ray caster's
//! normals.

use glam::{Affine3A, Quat, Vec3};
use kennel_render::gbuffer::{GBuffer, GSample};
use kennel_render::pinhole::PinholeModel;
use kennel_render::raster::CpuRasterizer;
use kennel_render::{pinhole_rays, GPU_OVERSAMPLE};
use kennel_scenes::class::Class;
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};

fn on_ground(s: &GSample) -> bool {
    s.surface.is_some_and(|x| {
        x.instance == 0 && matches!(x.class, Class::Terrain | Class::DriveableSurface)
    }) && s.range_m < 25.0
}

/// The largest turn of the normal (deg per metre between the points)
/// between horizontally adjacent ground pixels whose ranges are within 2 %,
/// and how many pairs there were.
fn largest_turn_deg_per_m(g: &GBuffer) -> (f32, usize) {
    let w = g.width as usize;
    let (mut worst, mut n) = (0.0f32, 0);
    for (i, pair) in g.samples.windows(2).enumerate() {
        if (i + 1) % w == 0 || !on_ground(&pair[0]) || !on_ground(&pair[1]) {
            continue;
        }
        // neighbouring points of the ground (not across a crest that hides
        // the ground behind it, metres further)
        let (a, b) = (pair[0].range_m, pair[1].range_m);
        if (a - b).abs() > 0.02 * a {
            continue;
        }
        // atan2 of the cross and dot products: exact for small angles, where
        // acos of a dot product near 1 has steps of 0.02 deg
        let (u, v) = (pair[0].normal_world, pair[1].normal_world);
        let angle_deg = u.cross(v).length().atan2(u.dot(v)).to_degrees();
        let apart_m =
            (pair[0].point_m(g.origin_world_m) - pair[1].point_m(g.origin_world_m)).length();
        worst = worst.max(angle_deg / apart_m.max(1e-3));
        n += 1;
    }
    (worst, n)
}

#[test]
fn relief_ground_is_shaded_smooth_by_both_g_buffer_sources() {
    let scene = Scene::generate(SceneType::Rural, Lighting::Day, 3).unwrap();
    let p = scene.corridor_point_m(-7.5);
    let ground = scene.terrain_height_m(p.x, p.y);
    // the thermal camera's view, looking along +x and 20 deg down
    let look = Quat::from_mat3(&glam::Mat3::from_cols(Vec3::NEG_Y, Vec3::NEG_Z, Vec3::X))
        * Quat::from_rotation_x(-20f32.to_radians());
    let pose = Affine3A::from_rotation_translation(look, Vec3::new(p.x, p.y, ground + 0.5));
    let rays = pinhole_rays(&PinholeModel::thermal(2));
    let world = WorldAt::new(&scene, 4.0);
    let cast = GBuffer::render(&world, &pose, &rays);
    let raster = CpuRasterizer::default();
    let cam = raster.camera(&rays, GPU_OVERSAMPLE);
    let (rasterized, _) = raster.gbuffer(&cam, &world, &pose, &rays);
    let (turn, pairs) = largest_turn_deg_per_m(&cast);
    eprintln!("ground normals: turn at most {turn:.3} deg/m over {pairs} neighbouring pairs");
    assert!(pairs > 20_000, "{pairs} pairs: the camera sees the ground");
    // the relief's own curvature: its normal turns by at most a k^2 =
    // 0.3 m x 0.53^2 / m^2, 4.8 deg per metre (layout::terrain_height_m)
    assert!(turn < 5.0, "{turn} deg/m");
    // the same normals from the rasterizer's views
    let (mut same, mut n) = (0, 0);
    for (a, b) in cast.samples.iter().zip(&rasterized.samples) {
        if on_ground(a) && on_ground(b) {
            n += 1;
            same += usize::from(a.normal_world.dot(b.normal_world) > 0.999_999);
        }
    }
    assert!(same as f64 > 0.999 * n as f64, "{same} of {n}");
    // the tiles' flat triangles, as they were shaded before: the two facets
    // of a tile differ by degrees across their shared edge, a turn of
    // hundreds of degrees per metre between pixels on either side
    let mesh = &scene.mesh;
    let tiles = scene.ground_normals.as_ref().unwrap().triangles.clone();
    let facet = |k: u32| {
        let [a, b, c] = mesh.triangle_m(k as usize);
        (b - a).cross(c - a).normalize()
    };
    let facet_step = tiles
        .clone()
        .step_by(2)
        .take(500)
        .map(|k| {
            facet(k)
                .dot(facet(k + 1))
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
        })
        .fold(0.0f32, f32::max);
    eprintln!("the two facets of a tile differ by up to {facet_step:.2} deg");
    assert!(facet_step > 1.0, "{facet_step}");
}
