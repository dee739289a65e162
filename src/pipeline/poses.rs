//! Sensor poses from the body trace: world_from_base, world_from_lidar,
//! the label grid frame, and the PAL strip's row shift caused by jitter.

use glam::{Affine3A, Mat3, Quat, Vec3};
use kennel_render::erp::ErpStrip;
use kennel_render::rig::Rig;
use kennel_sim::Episode;

use crate::config::GridFrame;

/// Pose helpers over one episode and rig.
#[derive(Debug)]
pub struct PoseSource<'a> {
    pub episode: &'a Episode,
    pub rig: &'a Rig,
}

impl PoseSource<'_> {
    /// world_from_base at `t_s` (actual, with jitter).
    pub fn world_from_base(&self, t_s: f64) -> Affine3A {
        let (p, r, _, _) = self.episode.pose_at(t_s);
        Affine3A::from_rotation_translation(r, p)
    }

    /// The smooth nominal world_from_base at `t_s`.
    pub fn nominal_world_from_base(&self, t_s: f64) -> Affine3A {
        let (_, _, p, r) = self.episode.pose_at(t_s);
        Affine3A::from_rotation_translation(r, p)
    }

    /// world_from_lidar at `t_s`.
    pub fn world_from_lidar(&self, t_s: f64) -> Affine3A {
        self.world_from_base(t_s) * self.rig.base_from_lidar
    }

    /// The grid frame at `t_s` as grid_from_world.
    pub fn grid_from_world(&self, t_s: f64, frame: GridFrame) -> Affine3A {
        let wl = self.world_from_lidar(t_s);
        match frame {
            GridFrame::Lidar => wl.inverse(),
            GridFrame::Gravity => {
                let fwd = wl.transform_vector3(Vec3::X);
                let yaw = fwd.y.atan2(fwd.x);
                Affine3A::from_rotation_translation(
                    Quat::from_rotation_z(yaw),
                    wl.translation.into(),
                )
                .inverse()
            }
        }
    }

    /// Vertical shift (rows, positive = image content moves down) that the jitter
    /// causes in the ERP strip's centre column at camera time `t_s`: the nominal
    /// forward horizon direction seen from the actual vs the nominal PAL pose.
    pub fn erp_row_shift_px(&self, t_s: f64, strip: &ErpStrip) -> f32 {
        let lidar_from_pal = self.rig.pal.lidar_from_camera();
        let nominal_wl = self.nominal_world_from_base(t_s) * self.rig.base_from_lidar;
        let actual_wl = self.world_from_lidar(t_s);
        let dir_world = nominal_wl.transform_vector3(Vec3::X);
        let row = |wl: Affine3A| {
            let pal_from_world = (wl * lidar_from_pal).inverse();
            strip
                .pixel(
                    pal_from_world
                        .transform_vector3(dir_world)
                        .normalize()
                        .as_dvec3(),
                )
                .1
        };
        (row(actual_wl) - row(nominal_wl)) as f32
    }
}

/// Rotation part of an affine map as a quaternion (proper rotations only).
pub fn rotation_of(a: &Affine3A) -> Quat {
    Quat::from_mat3(&Mat3::from(a.matrix3)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_scenes::{Lighting, Scene, SceneType};
    use kennel_sim::EpisodeConfig;

    #[test]
    fn pitch_jitter_shifts_the_strip_by_its_angle() {
        let scene = Scene::generate(SceneType::UrbanStreet, Lighting::Day, 1).unwrap();
        let ep = Episode::simulate(
            &scene,
            &EpisodeConfig {
                duration_s: 2.0,
                ..Default::default()
            },
            1,
            0,
        )
        .unwrap();
        let rig = Rig::panommocc(0.0, 0.0);
        let src = PoseSource {
            episode: &ep,
            rig: &rig,
        };
        let strip = ErpStrip::new(1);
        for k in 0..20 {
            let t = k as f64 * 0.1;
            let j = ep.sample_at(t).jitter;
            let shift = src.erp_row_shift_px(t, &strip);
            // nose-down pitch (positive) raises the forward horizon: content moves up (negative),
            // by pitch / (45 / 512 deg per row); roll and yaw barely move the centre column
            let want = -(j.pitch_rad.to_degrees()) / (45.0 / 512.0);
            assert!(
                (shift - want).abs() < 0.35 + 0.05 * want.abs(),
                "t {t}: {shift} vs {want}"
            );
        }
    }
}
