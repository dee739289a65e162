//! kennel-sim: the Go2 walking a route through a scene, with gait jitter.
//!
//! This first version moves the body kinematically: a smooth nominal
//! trajectory along the scene's route, plus a documented, seeded jitter model
//! (gait-induced roll/pitch/heave/yaw, terrain motion, actuator noise) scaled
//! by one `jitter` knob. The rapier multibody with a gait controller replaces
//! the jitter model without changing this crate's outputs (docs/ARCHITECTURE.md).

pub mod episode;
pub mod imu;
pub mod jitter;
pub mod route;

pub use episode::{Episode, EpisodeConfig, PoseSample, SimError};
pub use jitter::{JitterModel, JitterOffsets};
