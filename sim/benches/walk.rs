//! The physics walk's speed: a 10 s trot through the campus scene (controller,
//! rapier multibody, trace) against rapier alone holding the robot standing for
//! the same number of steps, in the same process.
//! `cargo bench -p kennel-sim --bench walk`; real-time factor = 10 s / median.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Quat, Vec3};
use kennel_scenes::{Lighting, Scene, SceneType};
use kennel_sim::go2::Gains;
use kennel_sim::robot::Robot;
use kennel_sim::terrain::Terrain;
use kennel_sim::{Episode, EpisodeConfig};
use std::hint::black_box;

fn walk(c: &mut Criterion) {
    let scene = Scene::generate(SceneType::Campus, Lighting::Day, 1).expect("scene");
    let cfg = EpisodeConfig {
        duration_s: 10.0,
        ..Default::default()
    };
    let mut g = c.benchmark_group("sim");
    g.sample_size(10);
    g.bench_function("trot_10s_campus", |b| {
        b.iter(|| Episode::simulate(black_box(&scene), &cfg, 1, 0).expect("no fall"))
    });
    // baseline: the same physics steps (10 s + warm-up at 5 ms) with fixed targets
    let terrain = Terrain::flat(0.0, 5.0);
    let q = [[0.0, 0.8, -1.5]; 4];
    let steps = ((10.0 + 2.2) / 0.005) as usize;
    g.bench_function("rapier_standing_same_steps", |b| {
        b.iter(|| {
            let mut r = Robot::new(
                &terrain,
                (Vec3::new(0.0, 0.0, 0.333), Quat::IDENTITY),
                &q,
                Vec3::ZERO,
                Gains {
                    kp_nm_per_rad: 150.0,
                    kd_nms_per_rad: 10.0,
                },
                (1.5, Vec3::ZERO),
                0.005,
            );
            for _ in 0..steps {
                r.set_targets(&q);
                r.step();
            }
            black_box(r.state())
        })
    });
    g.finish();
}

criterion_group!(benches, walk);
criterion_main!(benches);
