//! The label grid (RIG.md "Occupancy labels"): 64 x 64 x 16 voxels of 0.4 m,
//! x, y in [-12.8, 12.8] m, z in [-2.4, 4.0] m, in the LiDAR frame; arrays
//! are (X, Y, Z) in C order.

/// Grid size along x and y, along z, and the voxel edge (m).
pub const GRID_XY: usize = 64;
pub const GRID_Z: usize = 16;
pub const VOXEL_M: f32 = 0.4;
/// The grid's lower corner (m).
pub const X_MIN_M: f32 = -12.8;
pub const Z_MIN_M: f32 = -2.4;
/// Label ids 0 (free) .. 12.
pub const NUM_CLASSES: usize = 13;

/// The voxel holding point `p` (LiDAR frame, m), if inside the grid.
pub fn voxel_of(p: [f32; 3]) -> Option<[usize; 3]> {
    let i = ((p[0] - X_MIN_M) / VOXEL_M).floor();
    let j = ((p[1] - X_MIN_M) / VOXEL_M).floor();
    let k = ((p[2] - Z_MIN_M) / VOXEL_M).floor();
    let (n, nz) = (GRID_XY as f32, GRID_Z as f32);
    (i >= 0.0 && j >= 0.0 && k >= 0.0 && i < n && j < n && k < nz)
        .then_some([i as usize, j as usize, k as usize])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxel_indices_are_exact_at_the_edges() {
        assert_eq!(voxel_of([-12.8, -12.8, -2.4]), Some([0, 0, 0]));
        assert_eq!(voxel_of([0.0, 0.0, 0.0]), Some([32, 32, 6]));
        assert_eq!(voxel_of([12.79, 12.79, 3.99]), Some([63, 63, 15]));
        assert_eq!(voxel_of([12.8, 0.0, 0.0]), None);
        assert_eq!(voxel_of([0.0, 0.0, -2.41]), None);
    }
}
