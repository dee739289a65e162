//! kennel-model: VoxelHound-style occupancy models and their metrics.
//!
//! This version holds the benchmark metrics (RIG.md "Metric", with masks and
//! azimuth sectors) and VoxelHound's own parts in burn: VJC (vjc.rs), MIPF
//! (mipf.rs) and the losses (losses.rs). The encoders, the view transform, the
//! heads and training arrive with the rest of the model issue. burn 0.22 carries
//! the backend in the `Device`: `Device::flex()` on the CPU.

pub mod losses;
pub mod metrics;
pub mod mipf;
pub mod sectors;
pub mod vjc;
