//! A dropped G-buffer's samples are reused by the next camera (its own test
//! binary: the pool is process-wide, and other tests would take from it).

use glam::{Affine3A, Vec3};
use kennel_render::gbuffer::{GBuffer, SAMPLE_POOL};
use kennel_render::pinhole::PinholeModel;
use kennel_render::pinhole_rays;
use kennel_scenes::lighting::SceneLighting;
use kennel_scenes::material::ids;
use kennel_scenes::mesh::{Mesh, Surface};
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Class, Lighting, Scene, SceneType};

/// Flat ground 0.5 m below the cameras: the lower half of each image sees it.
fn scene() -> Scene {
    let mut m = Mesh::default();
    let ground = Surface {
        class: Class::Terrain,
        material: ids::GRASS,
        instance: 0,
    };
    let corner = |x: f32, y: f32| Vec3::new(x, y, -0.5);
    m.add_quad(
        corner(-50.0, -50.0),
        corner(50.0, -50.0),
        corner(50.0, 50.0),
        corner(-50.0, 50.0),
        ground,
    );
    let l = SceneLighting::new(Lighting::Day, 0.0);
    Scene::from_mesh(SceneType::Campus, Lighting::Day, 0, m, l, vec![], 1.0).unwrap()
}

#[test]
fn dropped_samples_serve_the_next_camera_with_the_same_result() {
    // two threads: the pool keeps two buffers, one per frame in flight
    let threads = rayon::ThreadPoolBuilder::new().num_threads(2).build();
    threads.unwrap().install(check_reuse);
}

fn check_reuse() {
    let scene = scene();
    let world = WorldAt::new(&scene, 0.0);
    // the cameras look along +z: turn +z to +x
    let pose = Affine3A::from_rotation_y(std::f32::consts::FRAC_PI_2);
    // thermal at 1/2 (81,920 pixels) and polarization at 1/4 (78,336), both
    // above the pool's minimum; the thermal one is the larger
    let big = pinhole_rays(&PinholeModel::thermal(2));
    let small = pinhole_rays(&PinholeModel::polar(4));
    assert!(big.dirs.len() > small.dirs.len());
    assert_eq!(SAMPLE_POOL.kept(), 0);

    let first = GBuffer::render(&world, &pose, &big);
    let (memory, want_big) = (first.samples.as_ptr(), first.samples.clone());
    assert!(want_big.iter().any(|s| s.surface.is_some()));
    drop(first);
    assert_eq!(SAMPLE_POOL.kept(), 1);
    // the same camera again: the same memory, the same samples
    let again = GBuffer::render(&world, &pose, &big);
    assert_eq!(again.samples.as_ptr(), memory);
    assert_eq!(again.samples, want_big);
    assert_eq!(SAMPLE_POOL.kept(), 0);
    drop(again);

    // a smaller camera takes the larger buffer and fills exactly its own pixels
    let reused = GBuffer::render(&world, &pose, &small);
    assert_eq!(reused.samples.as_ptr(), memory);
    assert_eq!(reused.samples.len(), small.dirs.len());
    let want_small = reused.samples.clone();
    // while it is in use the pool is empty: a second camera gets new memory
    let fresh = GBuffer::render(&world, &pose, &small);
    assert_ne!(fresh.samples.as_ptr(), memory);
    assert_eq!(fresh.samples, want_small);
    drop(fresh);
    drop(reused);
    // both kept; the larger request takes the one large enough
    assert_eq!(SAMPLE_POOL.kept(), 2);
    let large = GBuffer::render(&world, &pose, &big);
    assert_eq!(large.samples.as_ptr(), memory);
    assert_eq!(large.samples, want_big);
}
