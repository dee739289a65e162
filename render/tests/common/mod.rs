//! Helpers shared by the render crate's integration tests.

use glam::{Affine3A, Mat3, Vec3};

/// world_from_camera (x right, y down, z forward) at `eye` looking at `target`.
pub fn looking(eye: Vec3, target: Vec3) -> Affine3A {
    let z = (target - eye).normalize();
    let x = z.cross(Vec3::Z).normalize();
    let y = z.cross(x);
    Affine3A::from_mat3_translation(Mat3::from_cols(x, y, z), eye)
}
