//! kennel-model: VoxelHound-style occupancy models and their metrics.
//!
//! This version holds the benchmark metrics (RIG.md "Metric", with masks and
//! azimuth sectors) and VoxelHound's parts in burn: the image encoder
//! (encoder.rs), VJC (vjc.rs), the LSS view transform along given rays
//! (view.rs), the LiDAR voxels and 3-D encoder (lidar.rs), MIPF (mipf.rs), the
//! SECOND-FPN BEV encoder and occupancy head (bev.rs) and the losses
//! (losses.rs). Their assembly, the data reader and training follow. burn 0.22 carries
//! the backend in the `Device`: `Device::flex()` on the CPU.

/// The burn version the model is built with, for callers that hold its tensors.
pub use burn;

pub mod bev;
pub mod conv_rows;
pub mod encoder;
pub mod grid;
pub mod lidar;
pub mod losses;
pub mod metrics;
pub mod mipf;
pub mod sectors;
#[cfg(test)]
mod test_rng;
pub mod view;
pub mod vjc;
pub mod voxelhound;
