//! kennel-model: occupancy metrics for VoxelHound-style models.
//!
//! This version holds the benchmark metrics (RIG.md "Metric"); VoxelHound in
//! burn (VJC, MIPF, losses, training) arrives with the model issue.

pub mod metrics;
