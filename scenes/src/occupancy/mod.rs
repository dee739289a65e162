//! Occupancy ground truth in the PanoMMOcc grid (RIG.md "Occupancy labels"):
//! exact voxelization of the scene (oracle), the SurroundOcc protocol on the
//! simulated LiDAR, and visibility masks by 3D DDA.

pub mod dda;
pub mod grid;
pub mod protocol;
pub mod tri_box;
pub mod voxelize;

pub use grid::GridSpec;
