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
        let falls: Vec<String> = (0..n)
            .filter_map(|seed| {
                let scene = Scene::generate(scene_type, Lighting::Day, seed).expect("scene");
                Episode::simulate(&scene, &cfg, seed, 0)
                    .err()
                    .map(|e| format!("seed {seed}: {e}"))
            })
            .collect();
        println!("{} of {n} fell: {falls:?}", falls.len());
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
        "{scene_type} jitter {}: {:.1} s in {wall:.2} s (real-time factor {:.1}); RMS roll {:.2} deg, pitch {:.2} deg, yaw {:.2} deg, heave {:.2} cm; heave amplitude {:.2} cm; means roll {:.2} pitch {:.2} deg",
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
    );
}
