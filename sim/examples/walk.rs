//! Walks the Go2 through a scene and prints the body-motion statistics:
//! `cargo run --release -p kennel-sim --example walk -- SCENE JITTER SECONDS [SPEED]`
//! (for instance `campus 1.0 40`). `SEEDS=N` runs N scene seeds and counts falls.

use kennel_scenes::{Lighting, Scene, SceneType};
use kennel_sim::{BodyMotion, Episode, EpisodeConfig};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or(default.to_string());
    let scene_type: SceneType = arg(1, "campus").parse().expect("scene type");
    let cfg = EpisodeConfig {
        jitter: arg(2, "1.0").parse().expect("jitter"),
        duration_s: arg(3, "10").parse().expect("seconds"),
        speed_mps: arg(4, "1.0").parse().expect("speed"),
        ..Default::default()
    };
    if let Ok(n) = std::env::var("SEEDS") {
        let n: u64 = n.parse().expect("SEEDS");
        let (mut falls, mut reversed) = (Vec::new(), 0);
        let (mut nearest_actor_m, mut farthest_off_m) = (f32::INFINITY, 0.0f32);
        let mut nearest_edge_m = f32::INFINITY;
        for seed in 0..n {
            let scene = Scene::generate(scene_type, Lighting::Day, seed).expect("scene");
            reversed += usize::from(scene.route_m[0].x > scene.route_m[1].x);
            let ep = match Episode::simulate(&scene, &cfg, seed, 0) {
                Ok(ep) => ep,
                Err(e) => {
                    falls.push(format!("seed {seed}: {e}"));
                    continue;
                }
            };
            // the body's clearance from the route's line and from every actor
            let route_y = scene.route_m[0].y;
            for p in ep.trace.iter().step_by(20) {
                farthest_off_m = farthest_off_m.max((p.position_m.y - route_y).abs());
                let centre_off_m = (p.position_m.y - scene.corridor_centre_y_m).abs();
                nearest_edge_m = nearest_edge_m.min(scene.corridor_half_width_m - centre_off_m);
                let d = scene.nearest_actor_m(p.position_m.truncate(), p.t_s);
                nearest_actor_m = nearest_actor_m.min(d);
            }
        }
        println!(
            "{scene_type}: {} of {n} fell: {falls:?}; {reversed} walked -x; nearest actor {nearest_actor_m:.2} m, farthest off the route {farthest_off_m:.2} m, nearest the corridor's edge {nearest_edge_m:.2} m",
            falls.len(),
        );
        return;
    }
    let scene = Scene::generate(scene_type, Lighting::Day, 1).expect("scene");
    let t = Instant::now();
    let ep = match Episode::simulate(&scene, &cfg, 1, 0) {
        Ok(e) => e,
        Err(e) => {
            println!("error: {e}");
            return;
        }
    };
    let wall = t.elapsed().as_secs_f64();
    let m = BodyMotion::of(&ep.trace, cfg.gait_hz);
    println!(
        "{scene_type} jitter {}: {:.1} s in {wall:.2} s (real-time factor {:.1}); RMS roll {:.2} deg, pitch {:.2} deg, yaw {:.2} deg, heave {:.2} cm; heave amplitude {:.2} cm; means roll {:.2} pitch {:.2} deg; at f roll {:.2} yaw {:.2} deg, at 2f pitch {:.2} deg, heave {:.2} cm",
        cfg.jitter,
        cfg.duration_s,
        cfg.duration_s / wall,
        m.roll_rms_deg,
        m.pitch_rms_deg,
        m.yaw_rms_deg,
        m.heave_rms_m * 100.0,
        m.heave_amplitude_m * 100.0,
        m.roll_mean_deg,
        m.pitch_mean_deg,
        m.roll_at_f_deg,
        m.yaw_at_f_deg,
        m.pitch_at_2f_deg,
        m.heave_at_2f_m * 100.0,
    );
}
