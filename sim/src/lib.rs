//! kennel-sim: the Go2 walking a route through a scene, with gait jitter.
//!
//! The robot is a rapier multibody (go2.rs) on a height grid sampled from the
//! scene (terrain.rs), walked by a gait controller (gait.rs, ik.rs,
//! controller.rs) along the scene's route (route.rs). The body motion comes out
//! of the physics; the `jitter` knob scales its documented sources (jitter.rs).
//! episode.rs runs the loop and writes the 200 Hz trace and the IMU (imu.rs).

pub mod controller;
pub mod episode;
pub mod gait;
pub mod go2;
pub mod ik;
pub mod imu;
pub mod jitter;
pub mod motion;
mod nominal;
pub mod robot;
pub mod route;
pub mod terrain;
mod walker;

pub use episode::{Episode, EpisodeConfig, PoseSample, SimError};
pub use gait::Gait;
pub use jitter::{JitterOffsets, JitterSources};
pub use motion::BodyMotion;
