//! The pipeline of one dataset: config -> seed -> scene -> simulate -> render
//! -> occupancy -> write (docs/ARCHITECTURE.md, "data flow of one frame").

pub mod bench;
pub mod build_id;
pub mod camera_truth;
pub mod frame;
pub mod generate;
pub mod host_reference;
pub mod lidar_mask;
pub mod operator;
pub mod poses;
pub mod scene_export;
pub mod sequence;
pub mod timing;

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by Ctrl-C: no new frame starts; frames in flight finish and are journaled.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// True once an interrupt was requested.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}
