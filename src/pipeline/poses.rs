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

    /// Vertical shifts (rows, positive = image content moves down) that the
    /// jitter causes in the ERP strip at camera time `t_s`: the nominal
    /// horizon directions (elevation 0 of the smooth trajectory's LiDAR frame)
    /// seen from the actual vs the nominal PAL pose.
    pub fn erp_row_shifts(&self, t_s: f64, strip: &ErpStrip) -> RowShift {
        let nominal_wl = self.nominal_world_from_base(t_s) * self.rig.base_from_lidar;
        let actual_wl = self.world_from_lidar(t_s);
        row_shifts(
            &nominal_wl,
            &actual_wl,
            &self.rig.pal.lidar_from_camera(),
            strip,
        )
    }
}

/// The jitter's vertical shift of the ERP strip, in rows of the strip.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RowShift {
    /// At the strip's centre column: the nominal forward (LiDAR +x) horizon.
    pub centre_px: f32,
    /// Least-squares fit over the whole horizon of
    /// `mean + cos * cos(2 pi (x + 0.5) / W) + sin * sin(2 pi (x + 0.5) / W)`
    /// at strip column x (W columns): a rotation of the rig tilts the
    /// horizon into this sinusoid (pitch and roll each move one side up
    /// and the other down), so `mean_px` is what one image-wide vertical
    /// offset (VoxelHound's VJC) can undo.
    pub mean_px: f32,
    pub cos_px: f32,
    pub sin_px: f32,
}

/// Horizon directions the fit samples (5 deg apart).
const HORIZON_SAMPLES: usize = 72;

/// [`RowShift`] between a nominal and an actual world_from_lidar.
pub fn row_shifts(
    nominal_wl: &Affine3A,
    actual_wl: &Affine3A,
    lidar_from_pal: &Affine3A,
    strip: &ErpStrip,
) -> RowShift {
    let pixel = |wl: &Affine3A, dir_world: Vec3| {
        let pal_from_world = (*wl * *lidar_from_pal).inverse();
        strip.pixel(
            pal_from_world
                .transform_vector3(dir_world)
                .normalize()
                .as_dvec3(),
        )
    };
    let shift = |dir_lidar: Vec3| {
        let d = nominal_wl.transform_vector3(dir_lidar);
        let (x, y0) = pixel(nominal_wl, d);
        (x, pixel(actual_wl, d).1 - y0)
    };
    // normal equations of the fit on [1, cos, sin] of the nominal column's phase
    let (mut ata, mut atb) = (glam::DMat3::ZERO, glam::DVec3::ZERO);
    for k in 0..HORIZON_SAMPLES {
        let az = std::f32::consts::TAU * k as f32 / HORIZON_SAMPLES as f32;
        let (x, dy) = shift(Vec3::new(az.cos(), az.sin(), 0.0));
        let phase = std::f64::consts::TAU * x / strip.width as f64;
        let a = glam::DVec3::new(1.0, phase.cos(), phase.sin());
        ata += glam::DMat3::from_cols(a * a.x, a * a.y, a * a.z);
        atb += a * dy;
    }
    let c = ata.inverse() * atb;
    RowShift {
        centre_px: shift(Vec3::X).1 as f32,
        mean_px: c.x as f32,
        cos_px: c.y as f32,
        sin_px: c.z as f32,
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
    fn a_tilt_moves_the_horizon_as_a_sinusoid_of_zero_mean() {
        let rig = Rig::panommocc(0.0, 0.0);
        let lidar_from_pal = rig.pal.lidar_from_camera();
        let strip = ErpStrip::new(1);
        let deg_per_row = 45.0 / 512.0;
        let nominal = Affine3A::from_translation(Vec3::new(3.0, -2.0, 0.5));
        for (axis, name) in [
            (Vec3::Y, "pitch"),
            (Vec3::X, "roll"),
            (Vec3::new(0.6, 0.8, 0.0), "both"),
        ] {
            let tilt_deg = 1.5f32;
            let actual = nominal * Affine3A::from_axis_angle(axis, tilt_deg.to_radians());
            let r = row_shifts(&nominal, &actual, &lidar_from_pal, &strip);
            let amplitude = r.cos_px.hypot(r.sin_px);
            // the horizon tilts by the angle: +-1.5 deg = +-17.1 rows, mean 0
            assert!(
                (amplitude - tilt_deg / deg_per_row).abs() < 0.1,
                "{name}: {r:?}"
            );
            assert!(r.mean_px.abs() < 0.05, "{name}: {r:?}");
            // the sinusoid at the centre column is the centre's shift
            let (xc, _) =
                strip.pixel((lidar_from_pal.inverse().transform_vector3(Vec3::X)).as_dvec3());
            let phase = std::f64::consts::TAU as f32 * xc as f32 / strip.width as f32;
            let fit = r.mean_px + r.cos_px * phase.cos() + r.sin_px * phase.sin();
            assert!((fit - r.centre_px).abs() < 0.05, "{name}: {fit} vs {r:?}");
        }
        // the mean is 0 exactly at any rotation, not only small ones: each
        // direction's shift is minus its opposite's (docs/FORMAT.md)
        for (axis, deg) in [
            (Vec3::new(0.3, -0.9, 0.2), 6.0f32),
            (Vec3::new(1.0, 0.4, -0.5), 10.0),
            (Vec3::new(-0.2, 0.1, 1.0), 20.0),
        ] {
            let actual = nominal * Affine3A::from_axis_angle(axis.normalize(), deg.to_radians());
            let r = row_shifts(&nominal, &actual, &lidar_from_pal, &strip);
            assert!(r.mean_px.abs() < 1e-3, "{deg} deg: {r:?}");
            assert!(r.cos_px.hypot(r.sin_px) > 1.0, "{deg} deg: {r:?}");
        }
        // a pure pitch (nose down, positive about y) raises the forward horizon
        let pitched = nominal * Affine3A::from_rotation_y(1f32.to_radians());
        let r = row_shifts(&nominal, &pitched, &lidar_from_pal, &strip);
        assert!((r.centre_px + 1.0 / deg_per_row).abs() < 0.1, "{r:?}");
        // a pure heave moves no direction (the horizon is at infinity)
        let raised = Affine3A::from_translation(Vec3::Z * 0.02) * nominal;
        let r = row_shifts(&nominal, &raised, &lidar_from_pal, &strip);
        assert!(r.centre_px.abs() < 1e-3 && r.mean_px.abs() < 1e-3, "{r:?}");
    }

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
            let shift = src.erp_row_shifts(t, &strip).centre_px;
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
