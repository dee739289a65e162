//! Walks the Go2 through a scene and prints the body-motion statistics:
//! `cargo run --release -p kennel-sim --example walk -- campus 1.0 40`.

use kennel_scenes::{Lighting, Scene, SceneType};
use kennel_sim::{Episode, EpisodeConfig};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene_type: SceneType = args
        .get(1)
        .map_or("campus", |s| s)
        .parse()
        .expect("scene type");
    let jitter: f32 = args.get(2).map_or(1.0, |s| s.parse().expect("jitter"));
    let duration_s: f64 = args.get(3).map_or(10.0, |s| s.parse().expect("seconds"));
    let speed_mps: f32 = args.get(4).map_or(1.0, |s| s.parse().expect("speed"));
    let kp: f32 = args.get(5).map_or(120.0, |s| s.parse().expect("kp"));
    let kd: f32 = args.get(6).map_or(2.0, |s| s.parse().expect("kd"));
    let seed: u64 = std::env::var("SEED").map_or(1, |s| s.parse().expect("SEED"));
    let scene = Scene::generate(scene_type, Lighting::Day, seed).expect("scene");
    let cfg = EpisodeConfig {
        duration_s,
        jitter,
        speed_mps,
        kp_nm_per_rad: kp,
        kd_nms_per_rad: kd,
        base_height_m: std::env::var("BASE_H").map_or(0.31, |s| s.parse().expect("BASE_H")),
        gait_hz: std::env::var("GAIT_HZ").map_or(2.3, |s| s.parse().expect("GAIT_HZ")),
        gait: match std::env::var("GAIT").as_deref() {
            Ok("walk") => kennel_sim::Gait::Walk,
            Ok("pace") => kennel_sim::Gait::Pace,
            _ => kennel_sim::Gait::Trot,
        },
        ..Default::default()
    };
    if let Ok(n) = std::env::var("SEEDS") {
        let n: u64 = n.parse().expect("SEEDS");
        let mut falls = Vec::new();
        for seed in 0..n {
            let scene = Scene::generate(scene_type, Lighting::Day, seed).expect("scene");
            if let Err(e) = Episode::simulate(&scene, &cfg, seed, 0) {
                falls.push(format!("{seed}: {e}"));
            }
        }
        println!("{} of {n} fell: {falls:?}", falls.len());
        return;
    }
    let t = Instant::now();
    let terrain = kennel_sim::terrain::Terrain::from_scene(&scene).with_relief(0.007, 1);
    let t_grid = t.elapsed().as_secs_f64();
    let _c = terrain.collider();
    println!(
        "terrain grid {:.3} s, collider {:.3} s",
        t_grid,
        t.elapsed().as_secs_f64() - t_grid
    );
    let t = Instant::now();
    let ep = match Episode::simulate(&scene, &cfg, seed, 0) {
        Ok(e) => e,
        Err(e) => {
            println!("error: {e}");
            return;
        }
    };
    let wall = t.elapsed().as_secs_f64();
    if let Ok(path) = std::env::var("DUMP") {
        let mut out = String::from("t,pitch_deg,roll_deg,heave_cm,nom_pitch_deg,z,nz\n");
        for p in &ep.trace {
            let (_, np, _) = p.nominal_rotation.to_euler(glam::EulerRot::ZYX);
            out += &format!(
                "{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}\n",
                p.t_s,
                p.jitter.pitch_rad.to_degrees(),
                p.jitter.roll_rad.to_degrees(),
                p.jitter.heave_m * 100.0,
                np.to_degrees(),
                p.position_m.z,
                p.nominal_position_m.z
            );
        }
        std::fs::write(path, out).unwrap();
    }
    let s: Vec<_> = ep.trace.iter().filter(|p| p.t_s >= 0.0).collect();
    let n = s.len() as f32;
    let rms = |f: &dyn Fn(&kennel_sim::PoseSample) -> f32| {
        let m = s.iter().map(|p| f(p)).sum::<f32>() / n;
        let r = (s.iter().map(|p| (f(p) - m).powi(2)).sum::<f32>() / n).sqrt();
        (m, r)
    };
    let (mr, rr) = rms(&|p| p.jitter.roll_rad.to_degrees());
    let (mp, rp) = rms(&|p| p.jitter.pitch_rad.to_degrees());
    let (my, ry) = rms(&|p| p.jitter.yaw_rad.to_degrees());
    let (mh, rh) = rms(&|p| p.jitter.heave_m * 100.0);
    let amp = |f: &dyn Fn(&kennel_sim::PoseSample) -> f32| {
        let mut v: Vec<f32> = s.iter().map(|p| f(p)).collect();
        v.sort_by(f32::total_cmp);
        (v[v.len() * 95 / 100] - v[v.len() * 5 / 100]) / 2.0
    };
    let ha = amp(&|p| p.jitter.heave_m * 100.0);
    // per gait cycle: half the heave's range, median over cycles
    let period = 1.0 / cfg.gait_hz as f64;
    let mut halves = Vec::new();
    let mut k = 0.0;
    while (k + 1.0) * period <= duration_s {
        let (lo, hi) = s
            .iter()
            .filter(|p| p.t_s >= k * period && p.t_s < (k + 1.0) * period)
            .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                (lo.min(p.jitter.heave_m), hi.max(p.jitter.heave_m))
            });
        halves.push((hi - lo) * 50.0);
        k += 1.0;
    }
    halves.sort_by(f32::total_cmp);
    let ha_cycle = halves[halves.len() / 2];
    println!("heave per-cycle half range median {ha_cycle:.2} cm");
    let lat = s
        .iter()
        .map(|p| (p.position_m - p.nominal_position_m).truncate().length())
        .fold(0.0f32, f32::max);
    println!(
        "{scene_type} jitter {jitter}: {:.1} s in {wall:.2} s (RTF {:.1}); roll {mr:.2}+-{rr:.2} deg, pitch {mp:.2}+-{rp:.2} deg, yaw {my:.2}+-{ry:.2} deg, heave {mh:.2}+-{rh:.2} cm (amplitude {ha:.2}); max xy error {lat:.3} m; resets {}",
        duration_s,
        duration_s / wall,
        ep.resets_s.len()
    );
}
