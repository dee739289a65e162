//! `kennel bench`: the pipeline on a fixed config (one sequence, full
//! resolution unless the config says otherwise) with per-stage timings.

use super::generate::{generate, GenerateOptions};
use super::host_reference;
use super::timing::median;
use crate::config::{Config, Overrides};
use anyhow::Result;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// Runs of the host reference before the frames, and again after them.
const REFERENCE_RUNS: usize = 5;

/// Frames at the start of a run that warm it up (see [`sustained_frames_per_s`]).
const WARMUP_FRAMES: usize = 8;

/// The frame rate of a run of `seconds` whose frames ended at `done_s`
/// (seconds from the first frame's start; the frames of a batch share its
/// end), with the time of the batches that hold the first
/// [`WARMUP_FRAMES`] replaced by what the later frames took each; None
/// without as many later frames again to tell their pace.
fn sustained_frames_per_s(done_s: &[f64], seconds: f64) -> Option<f64> {
    let n = done_s.len();
    if n <= WARMUP_FRAMES {
        return None;
    }
    // the warm-up ends with a batch: every frame done by the 8th's end
    let end = done_s[WARMUP_FRAMES - 1];
    let w = done_s.iter().filter(|&&d| d <= end).count();
    if n < 2 * w.max(WARMUP_FRAMES) + 1 {
        return None;
    }
    let pace_s = (done_s[n - 1] - done_s[w - 1]) / (n - w) as f64;
    let excess_s = (done_s[w - 1] - w as f64 * pace_s).max(0.0);
    Some(n as f64 / (seconds - excess_s))
}

/// Runs the benchmark and returns its JSON report.
/// Its dataset goes to a scratch folder that is removed when it returns,
/// on an error too.
pub fn bench(config: Option<PathBuf>, frames: u32) -> Result<serde_json::Value> {
    let base = Config::load(config.as_deref())?;
    let scratch = tempfile::Builder::new().prefix("kennel-bench-").tempdir()?;
    let dir = scratch.path().join("out");
    let overrides = Overrides {
        sequences: Some(1),
        frames: Some(frames),
        ..Default::default()
    };
    let cfg = base.clone().with_overrides(&overrides)?;
    let cfg_path = scratch.path().join("config.toml");
    std::fs::write(&cfg_path, base.to_toml())?;
    let opts = GenerateOptions {
        config: Some(cfg_path.clone()),
        out: dir.clone(),
        overrides,
        progress: false,
        ..Default::default()
    };
    let reference_before = host_reference::reference_ms(REFERENCE_RUNS);
    let t0 = Instant::now();
    let rep = generate(&opts)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let reference_after = host_reference::reference_ms(REFERENCE_RUNS);
    let reference = median([reference_before.clone(), reference_after.clone()].concat());
    let (_, seq) = &rep.sequences[0];
    let col =
        |f: fn(&super::timing::StageTimes) -> f64| median(seq.frame_times.iter().map(f).collect());
    let n = frames as f64;
    let frames_per_s = n / (wall_s - rep.setup_ms * 1e-3);
    let sustained = sustained_frames_per_s(&seq.frames_done_s, wall_s - rep.setup_ms * 1e-3);
    let report = json!({
        "config": {"resolution_divisor": cfg.rig.resolution_divisor, "frames": frames, "scene": cfg.scene_of(0).name(), "lighting": cfg.lighting_of(0).name(), "threads": rayon::current_num_threads(), "renderer": cfg.rig.renderer, "adapter": rep.adapter},
        "stages_ms": {
            "scene": seq.scene_ms / n,
            "physics": seq.physics_ms / n,
            "lidar_protocol_prepass": seq.aggregate_ms / n,
            "lidar": col(|t| t.lidar_ms),
            "pal": col(|t| t.pal_ms),
            "thermal": col(|t| t.thermal_ms),
            "polar": col(|t| t.polar_ms),
            "camera_truth_images_and_masks": col(|t| t.camera_truth_ms),
            "occupancy_oracle_and_lidar_mask": col(|t| t.occupancy_ms),
            "occupancy_protocol": col(|t| t.protocol_ms),
            "encode_write": col(|t| t.encode_write_ms),
        },
        "stages_note": "median per frame over the run's frames (wall time on the frame's thread; frames run in parallel); scene, physics and the protocol pre-pass are per sequence, divided by its frames",
        "scene_build_ms": seq.scene_ms,
        "setup_ms": rep.setup_ms,
        "wall_s": wall_s,
        "frames_per_s": frames_per_s,
        "frames_per_s_sustained": sustained,
        "frames_per_s_sustained_note": format!("frames_per_s with the warm-up of the first {WARMUP_FRAMES} frames (fresh memory zeroed by the kernel, the caches and, at night, the lamp shadow maps) taken out: those frames counted at the later frames' pace; what a 400-frame sequence sustains, whose warm-up is one-off (null without twice the frames of the batches that hold the first {WARMUP_FRAMES}: {} frames on two threads, 33 on 16)", 2 * WARMUP_FRAMES + 1),
        "host_reference_ms": {"before": median(reference_before), "after": median(reference_after)},
        "frame_ms_per_reference_ms": 1e3 / frames_per_s / reference,
        "host_reference_note": "host_reference_ms: median wall time of a fixed workload (float arithmetic and random gathers on every thread, src/pipeline/host_reference.rs) run before and after the frames; frame_ms_per_reference_ms: a frame's wall time over the reference's median. The reference tells the host's speed phase (slower runs: a slower host) but its ratio to the frame time is not stable across phases, so compare builds by alternating runs",
        "frames_per_s_with_setup": n / wall_s,
        "frames_per_s_note": "frames_per_s: the frames over the sequence's wall time (scene, walk, every frame, its files), the first frames' warm-up included (see frames_per_s_sustained); frames_per_s_with_setup adds the one-off setup (sensor lookup tables, wgpu device) of this short run",
    });
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_warm_up_is_counted_at_the_later_pace() {
        // 8 frames of 1 s each, then 24 of 0.5 s, in pairs; 4 s before the frames
        let done: Vec<f64> = (0..32)
            .map(|k: usize| {
                let pair_end = k / 2 * 2 + 2;
                if pair_end <= 8 {
                    pair_end as f64
                } else {
                    8.0 + (pair_end - 8) as f64 * 0.5
                }
            })
            .collect();
        let seconds = 4.0 + done[31];
        // the warm-up takes 8 s where the pace gives 4: 32 frames in 24 - 4 s
        let got = sustained_frames_per_s(&done, seconds).unwrap();
        assert!((got - 32.0 / 20.0).abs() < 1e-12, "{got}");
        // a steady run is its own rate
        let steady: Vec<f64> = (0..32).map(|k| (k / 2 * 2 + 2) as f64 * 0.5).collect();
        let got = sustained_frames_per_s(&steady, 1.0 + 16.0).unwrap();
        assert!((got - 32.0 / 17.0).abs() < 1e-12, "{got}");
        assert_eq!(sustained_frames_per_s(&done[..16], 10.0), None);
        // batches of 16 (16 threads), steady at c = 2 s a batch: 8 frames/s
        let wide: Vec<f64> = (0..48).map(|k| (k / 16 + 1) as f64 * 2.0).collect();
        let got = sustained_frames_per_s(&wide, 6.0).unwrap();
        assert!((got - 8.0).abs() < 1e-12, "{got}");
        // and a slow first batch counts at the later pace: 48 in 3 x 2 s
        let slow: Vec<f64> = wide.iter().map(|&d| d + 3.0).collect();
        let got = sustained_frames_per_s(&slow, 9.0).unwrap();
        assert!((got - 8.0).abs() < 1e-12, "{got}");
        // 32 frames of 16 a batch tell no pace beyond the warm-up's batch
        assert_eq!(sustained_frames_per_s(&wide[..32], 4.0), None);
    }
}
