//! Scene build, ray casts (kennel's BVH against parry3d's, same rays, same
//! process), oracle voxelization and DDA masks at one pose on the route.
//! `cargo bench -p kennel-scenes`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use glam::{Affine3A, Vec3};
use kennel_scenes::occupancy::dda::mark_segment;
use kennel_scenes::occupancy::voxelize::voxelize_world;
use kennel_scenes::occupancy::GridSpec;
use kennel_scenes::{Lighting, Scene, SceneType};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;
use rand::{Rng, SeedableRng};

const RAYS: usize = 20_000;

fn rays(origin: Vec3) -> Vec<(Vec3, Vec3)> {
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    (0..RAYS)
        .map(|_| {
            let az = r.random_range(0.0..std::f32::consts::TAU);
            let el = r.random_range(-0.5f32..0.9);
            (
                origin,
                Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()),
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    for t in [SceneType::UrbanStreet, SceneType::Forest] {
        c.bench_function(&format!("scene_build/{t}"), |b| {
            b.iter(|| Scene::generate(t, Lighting::Day, 1).unwrap())
        });
        let scene = Scene::generate(t, Lighting::Day, 1).unwrap();
        let p = scene.corridor_point_m(0.0);
        let origin = Vec3::new(p.x, p.y, scene.ground_height_m(p.x, p.y, 2.0) + 0.5);
        let rs = rays(origin);
        let mut g = c.benchmark_group(format!("raycast/{t}"));
        g.throughput(Throughput::Elements(RAYS as u64));
        g.bench_function("kennel_bvh", |b| {
            b.iter(|| {
                rs.iter()
                    .filter(|(o, d)| scene.cast_ray(*o, *d, 90.0).is_some())
                    .count()
            })
        });
        let world = scene.at(10.0);
        g.bench_function("kennel_bvh_with_actors", |b| {
            b.iter(|| {
                rs.iter()
                    .filter(|(o, d)| world.cast_ray(*o, *d, 90.0).is_some())
                    .count()
            })
        });
        let parry =
            TriMesh::new(scene.mesh.vertices_m.clone(), scene.mesh.triangles.clone()).unwrap();
        g.bench_function("parry3d_trimesh", |b| {
            b.iter(|| {
                rs.iter()
                    .filter(|(o, d)| {
                        parry
                            .cast_local_ray_and_get_normal(&Ray::new(*o, *d), 90.0, true)
                            .is_some()
                    })
                    .count()
            })
        });
        g.finish();
        // sun shadow rays from the surface points those rays hit: the sun
        // grid against the BVH (the grid is built by the first query)
        let sun = scene.lighting.sun_direction;
        let points: Vec<Vec3> = rs
            .iter()
            .filter_map(|(o, d)| scene.cast_ray(*o, *d, 90.0))
            .map(|h| h.point_m + h.normal * 2e-3)
            .collect();
        let mut g = c.benchmark_group(format!("sun_shadow/{t}"));
        g.throughput(Throughput::Elements(points.len() as u64));
        g.bench_function("bvh", |b| {
            b.iter(|| {
                points
                    .iter()
                    .filter(|p| scene.occluded_ray(**p, sun, 400.0))
                    .count()
            })
        });
        g.bench_function("sun_grid", |b| {
            b.iter(|| {
                points
                    .iter()
                    .filter(|p| scene.occluded_towards_sun(**p, 400.0))
                    .count()
            })
        });
        g.finish();
        let tris: Vec<[Vec3; 3]> = (0..scene.mesh.triangles.len())
            .map(|i| scene.mesh.triangle_m(i))
            .collect();
        c.bench_function(&format!("sun_grid_build/{t}"), |b| {
            b.iter(|| kennel_scenes::sun_grid::SunGrid::build(&tris, sun))
        });
        let grid = GridSpec::default();
        let grid_from_world = Affine3A::from_translation(-origin);
        c.bench_function(&format!("oracle_voxelize/{t}"), |b| {
            b.iter(|| voxelize_world(&world, &grid_from_world, &grid))
        });
        let segments: Vec<(Vec3, Vec3)> = rs
            .iter()
            .map(|(o, d)| {
                (
                    *o - origin,
                    *o - origin + *d * world.cast_ray(*o, *d, 90.0).map_or(40.0, |h| h.hit.range_m),
                )
            })
            .collect();
        c.bench_function(&format!("mask_dda_20k_rays/{t}"), |b| {
            b.iter_batched(
                || vec![0u8; grid.len()],
                |mut m| {
                    for (a, e) in &segments {
                        mark_segment(&mut m, &grid, *a, *e);
                    }
                    m
                },
                BatchSize::LargeInput,
            )
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
