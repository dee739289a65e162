//! Per-frame stage timings for `kennel bench`.

use serde::Serialize;
use std::time::Instant;

/// Milliseconds spent in each stage of one frame (wall time on the frame's thread).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StageTimes {
    pub lidar_ms: f64,
    pub pal_ms: f64,
    pub thermal_ms: f64,
    pub polar_ms: f64,
    /// The cameras' ground-truth images and visibility masks
    /// ([`super::camera_truth::CameraTruth`]).
    pub camera_truth_ms: f64,
    /// Oracle labels and the LiDAR's visibility mask.
    pub occupancy_ms: f64,
    /// Protocol labels of the frame from the aggregated cloud.
    pub protocol_ms: f64,
    pub encode_write_ms: f64,
}

/// Runs `f` and adds its wall time in ms to `slot`.
pub fn timed<T>(slot: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    *slot += t.elapsed().as_secs_f64() * 1e3;
    out
}

/// Median of a list (0 for an empty list).
pub fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
