//! The sensor rig on the Go2 (RIG.md "Sensor mast"): the LiDAR on the base,
//! the cameras relative to the LiDAR, and the camera latency.

use glam::{Affine3A, DMat3, DVec3, Mat3, Vec3};

/// A camera's extrinsic as the calibration files store it: p_c = R p_L + t.
/// R may be improper: the published PAL calibration carries a sign flip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extrinsic {
    /// camera_from_lidar rotation part (3x3).
    pub rotation: DMat3,
    /// camera_from_lidar translation (m).
    pub translation_m: DVec3,
}

impl Extrinsic {
    /// camera_from_lidar as an affine map (f32).
    pub fn camera_from_lidar(&self) -> Affine3A {
        Affine3A::from_mat3_translation(self.rotation.as_mat3(), self.translation_m.as_vec3())
    }

    /// lidar_from_camera.
    pub fn lidar_from_camera(&self) -> Affine3A {
        self.camera_from_lidar().inverse()
    }

    /// The camera centre in the LiDAR frame (m).
    pub fn center_in_lidar_m(&self) -> DVec3 {
        -(self.rotation.inverse() * self.translation_m)
    }

    /// A forward-looking OpenCV camera (x right, y down, z along LiDAR +x) at `center_m`.
    pub fn forward_looking(center_in_lidar_m: DVec3) -> Extrinsic {
        // rows: c_x = -L_y, c_y = -L_z, c_z = L_x
        let r = DMat3::from_cols(
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(0.0, -1.0, 0.0),
        );
        Extrinsic {
            rotation: r,
            translation_m: -(r * center_in_lidar_m),
        }
    }

    /// The same camera turned by `yaw_rad` about the LiDAR's z axis (position and view).
    pub fn yawed(self, yaw_rad: f64) -> Extrinsic {
        // camera_from_lidar' = camera_from_lidar * lidar_from_lidar', lidar_from_lidar' = Rz(-yaw)
        let r = self.rotation * DMat3::from_rotation_z(-yaw_rad);
        Extrinsic {
            rotation: r,
            translation_m: self.translation_m,
        }
    }
}

/// The rig: where every sensor sits.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// base_from_lidar.
    pub base_from_lidar: Affine3A,
    pub pal: Extrinsic,
    pub thermal: Extrinsic,
    pub polar: Extrinsic,
    /// Camera capture time minus LiDAR frame time (s).
    pub camera_latency_s: f64,
}

/// LiDAR origin above the base origin (m): with the base at 0.31 m the MID-360
/// sits about 0.5 m above the ground (RIG.md: 0.45-0.55 m, estimate).
pub const LIDAR_ABOVE_BASE_M: f32 = 0.19;

impl Rig {
    /// The PanoMMOcc rig. `lidar_mount_yaw_deg` rotates the LiDAR on the body
    /// (0: robot forward = LiDAR +x, the default of RIG.md).
    pub fn panommocc(lidar_mount_yaw_deg: f64, camera_latency_s: f64) -> Rig {
        let base_from_lidar = Affine3A::from_mat3_translation(
            Mat3::from_rotation_z(lidar_mount_yaw_deg.to_radians() as f32),
            Vec3::new(0.02, 0.0, LIDAR_ABOVE_BASE_M),
        );
        // RIG.md: PAL camera_from_lidar = Rz(~0.9 deg) * diag(1, 1, -1), t = (-7.1, 17.3, 276.5) mm.
        let yaw = 0.9f64.to_radians();
        let pal_r = DMat3::from_rotation_z(yaw) * DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0));
        let pal = Extrinsic {
            rotation: pal_r,
            translation_m: DVec3::new(-7.1, 17.3, 276.5) * 1e-3,
        };
        // polarization 0.11 m above the LiDAR and thermal beside it, both looking robot
        // forward: with the LiDAR yawed by theta on the body, that is LiDAR +x turned by -theta.
        let to_robot_forward = -lidar_mount_yaw_deg.to_radians();
        let polar =
            Extrinsic::forward_looking(DVec3::new(0.03, 0.035, 0.11)).yawed(to_robot_forward);
        let thermal =
            Extrinsic::forward_looking(DVec3::new(0.03, -0.035, 0.11)).yawed(to_robot_forward);
        Rig {
            base_from_lidar,
            pal,
            thermal,
            polar,
            camera_latency_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_cameras_look_robot_forward_whatever_the_lidar_yaw() {
        for yaw_deg in [0.0, 90.0, -30.0] {
            let rig = Rig::panommocc(yaw_deg, 0.0);
            let base_from_polar = rig.base_from_lidar * rig.polar.lidar_from_camera();
            let fwd = base_from_polar.transform_vector3(Vec3::Z);
            assert!((fwd - Vec3::X).length() < 1e-5, "yaw {yaw_deg}: {fwd}");
            let c = base_from_polar.transform_point3(Vec3::ZERO);
            assert!(
                (c - Vec3::new(0.05, 0.035, LIDAR_ABOVE_BASE_M + 0.11)).length() < 1e-5,
                "yaw {yaw_deg}: {c}"
            );
        }
    }

    #[test]
    fn pal_sits_above_the_lidar_looking_up() {
        let rig = Rig::panommocc(0.0, 0.0);
        let c = rig.pal.center_in_lidar_m();
        // RIG.md: (7.1, -17.3, 276.5) mm up to the 0.9 deg yaw
        assert!(
            (c - DVec3::new(7.1e-3, -17.3e-3, 0.2765)).length() < 0.001,
            "{c}"
        );
        // optical axis is camera -z: in the LiDAR frame it points up
        let axis = rig.pal.lidar_from_camera().transform_vector3(Vec3::NEG_Z);
        assert!(axis.z > 0.999);
        // forward cameras look along LiDAR +x
        let fwd = rig.polar.lidar_from_camera().transform_vector3(Vec3::Z);
        assert!((fwd - Vec3::X).length() < 1e-6);
        let right = rig.thermal.lidar_from_camera().transform_vector3(Vec3::X);
        assert!((right - Vec3::NEG_Y).length() < 1e-6);
    }
}
