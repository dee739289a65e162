//! What a frame keeps of a camera's G-buffer once the camera is shaded: its
//! ground-truth images (FORMAT.md gt/) and the voxels it saw (occ3d's
//! camera masks). The G-buffer itself (113 MB for the PAL panorama at full
//! resolution, 55 MB for the polarization camera) is dropped right after, so
//! a frame never holds more than one camera's G-buffer.

use glam::{Affine3A, Vec3, Vec3A};
use kennel_render::gbuffer::{truth_images, GBuffer, GSample};
use kennel_scenes::occupancy::dda::mark_segment;
use kennel_scenes::occupancy::GridSpec;

/// Length of camera mask rays without a return (m).
const SKY_RAY_M: f32 = 40.0;

/// One camera's ground truth for the writer.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraTruth {
    /// Class ids per pixel (0 for sky and invalid pixels).
    pub semantic: Vec<u8>,
    /// Depth per pixel in millimetres (0: no return).
    pub depth_mm: Vec<u16>,
    /// Instance ids per pixel (0 for stuff, sky and invalid pixels).
    pub instance: Vec<u16>,
    /// Voxels of the grid the camera saw (1) or not (0).
    pub mask: Vec<u8>,
}

impl CameraTruth {
    /// The images of `samples` (depth along the world axis `depth_along`, or
    /// along the ray for `None`) and the mask of `g`'s rays, one every
    /// `stride` pixels (the images may be a part of `g`, as the ERP strip is
    /// of the PAL panorama).
    pub fn of(
        samples: &[GSample],
        depth_along: Option<Vec3>,
        g: &GBuffer,
        grid_from_world: &Affine3A,
        grid: &GridSpec,
        stride: usize,
    ) -> CameraTruth {
        let ((semantic, depth_mm, instance), mask) = rayon::join(
            || truth_images(samples, depth_along),
            || camera_mask(g, grid_from_world, grid, stride),
        );
        CameraTruth {
            semantic,
            depth_mm,
            instance,
            mask,
        }
    }
}

/// Angular spacing of the camera rays traced for the visibility masks (deg):
/// 1.1 deg leaves gaps of at most 0.35 m at 18 m, the grid's corner, under a voxel (0.4 m).
pub const MASK_RAY_PITCH_DEG: f64 = 1.1;

/// Pixel stride that gives mask rays about `MASK_RAY_PITCH_DEG` apart.
pub fn mask_stride(pixel_pitch_deg: f64) -> usize {
    ((MASK_RAY_PITCH_DEG / pixel_pitch_deg).round() as usize).max(1)
}

/// Voxels seen by a camera: DDA along every `stride`-th pixel ray (both axes)
/// up to its hit, or `SKY_RAY_M` for rays without one, and the voxel of
/// every pixel's hit. The strided rays sweep the free space in front of the
/// surfaces (volumes, which rays 1.1 deg apart do not miss); the hits mark the
/// surfaces themselves, which they alone would miss where the rays graze:
/// at 10 m a ray 1.1 deg lower meets the ground 2.5 m nearer, and crosses
/// the ground's voxel layer only in its last metre.
pub fn camera_mask(
    g: &GBuffer,
    grid_from_world: &Affine3A,
    grid: &GridSpec,
    stride: usize,
) -> Vec<u8> {
    let mut mask = vec![0u8; grid.len()];
    let origin = grid_from_world.transform_point3(g.origin_world_m);
    let w = g.width as usize;
    for y in (stride / 2..g.height as usize).step_by(stride) {
        for x in (stride / 2..w).step_by(stride) {
            let s = &g.samples[y * w + x];
            if s.is_invalid() {
                continue;
            }
            let len = if s.surface.is_some() {
                s.range_m
            } else {
                SKY_RAY_M
            };
            let end = g.origin_world_m + s.dir_world * len.min(SKY_RAY_M * 2.0);
            mark_segment(
                &mut mask,
                grid,
                origin,
                grid_from_world.transform_point3(end),
            );
        }
    }
    // the hit as `origin + dir * range` in SIMD lanes (the same arithmetic)
    let origin_world = Vec3A::from(g.origin_world_m);
    for s in g.samples.iter().filter(|s| s.surface.is_some()) {
        let hit = origin_world + Vec3A::from(s.dir_world) * s.range_m;
        if let Some(i) = grid.index_of_a(grid_from_world.transform_point3a(hit)) {
            mask[grid.flat(i)] = 1;
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_render::lidar::{scan_frame, ScanPattern};
    use kennel_render::rig::Rig;
    use kennel_render::SensorSuite;
    use kennel_scenes::lighting::SceneLighting;
    use kennel_scenes::material::ids;
    use kennel_scenes::mesh::{Mesh, Surface};
    use kennel_scenes::Scene;
    use kennel_scenes::{Class, Lighting, SceneType};

    /// A flat ground at z = -0.5 and a wall whose face is at x = 4 m, 6 m wide.
    fn wall_scene() -> Scene {
        let mut m = Mesh::default();
        let g = Surface {
            class: Class::Terrain,
            material: ids::GRASS,
            instance: 0,
        };
        m.add_quad(
            Vec3::new(-30.0, -30.0, -0.5),
            Vec3::new(30.0, -30.0, -0.5),
            Vec3::new(30.0, 30.0, -0.5),
            Vec3::new(-30.0, 30.0, -0.5),
            g,
        );
        let w = Surface {
            class: Class::Building,
            material: ids::BRICK,
            instance: 1,
        };
        m.add_box(Vec3::new(4.5, 0.0, 2.0), Vec3::new(1.0, 6.0, 5.0), 0.0, w);
        Scene::from_mesh(
            SceneType::Campus,
            Lighting::Day,
            0,
            m,
            SceneLighting::new(Lighting::Day, 0.0),
            vec![],
            1.0,
        )
        .unwrap()
    }

    #[test]
    fn every_voxel_holding_a_visible_surface_is_observed() {
        // a camera 0.78 m above flat ground (the PAL's height), the ground
        // 0.1 m below its voxel layer's top (as under the LiDAR, 0.5 m above
        // it); rays 0.05 deg apart looking 0 .. 30 deg in azimuth and
        // -10 .. -1 deg in elevation; the mask rays every 22 pixels (1.1 deg),
        // as the real resolution's stride
        let grid = GridSpec::default();
        let (ground_z, height) = (-0.9, 0.78);
        let (w, h) = (600usize, 180usize);
        let ground = Surface {
            class: Class::DriveableSurface,
            material: ids::ASPHALT,
            instance: 0,
        };
        let samples = (0..w * h)
            .map(|i| {
                let az = ((i % w) as f32 * 0.05).to_radians();
                let el = (-10.0 + (i / w) as f32 * 0.05).to_radians();
                let dir = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                GSample::hit(-height / dir.z, dir, Vec3::Z, ground)
            })
            .collect();
        let g = GBuffer {
            width: w as u32,
            height: h as u32,
            origin_world_m: Vec3::new(0.0, 0.0, ground_z + height),
            samples,
        };
        let mask = camera_mask(&g, &Affine3A::IDENTITY, &grid, 22);
        // the ground's voxel layer (z -1.2 .. -0.8) from 5 m (beyond the
        // -10 deg ray's 4.4 m) to 12 m, within 3 .. 27 deg of azimuth: all
        // hold hits, all observed (the strided rays alone cross the layer in
        // their last 13 %, leaving gaps of up to a metre)
        let layer = grid.index_of(Vec3::new(0.0, 0.0, ground_z)).unwrap()[2];
        let mut checked = 0;
        for ix in 0..grid.dims[0] {
            for iy in 0..grid.dims[1] {
                let c = grid.center_m([ix, iy, layer]);
                let (r, az) = (c.truncate().length(), c.y.atan2(c.x).to_degrees());
                if (5.0..12.0).contains(&r) && (3.0..27.0).contains(&az) {
                    checked += 1;
                    assert_eq!(mask[grid.flat([ix, iy, layer])], 1, "ground at {c}");
                }
            }
        }
        assert!(checked > 100, "{checked} voxels checked");
        // and nothing below the ground
        for f in 0..grid.len() {
            assert!(mask[f] == 0 || grid.unflat(f)[2] >= layer);
        }
    }

    #[test]
    fn voxels_behind_a_wall_are_unobserved() {
        let scene = wall_scene();
        let grid = GridSpec::default();
        let pts = scan_frame(
            &scene,
            &ScanPattern::Synthetic,
            0,
            0.0,
            &|_| Affine3A::IDENTITY,
            1,
        );
        // the pipeline's LiDAR mask, to the measured points
        let mask_lidar = crate::pipeline::lidar_mask::lidar_mask(&pts, &Affine3A::IDENTITY, &grid);
        let suite = SensorSuite::new(8, ScanPattern::Synthetic);
        // the polarization camera at the LiDAR origin looking along +x
        let cam =
            kennel_render::rig::Extrinsic::forward_looking(glam::DVec3::ZERO).lidar_from_camera();
        let (_, g) = suite.render_polar(&scene.at(0.0), &cam, 1);
        let mask_camera = camera_mask(&g, &Affine3A::IDENTITY, &grid, 1);
        // the PAL (looking up, 0.28 m above the LiDAR): the whole valid band, down to -10 deg
        let pal_pose = Rig::panommocc(0.0, 0.0).pal.lidar_from_camera();
        let pal = suite.render_pal(&scene.at(0.0), &pal_pose, 1);
        let mask_pal = camera_mask(&pal.pano_gbuffer, &Affine3A::IDENTITY, &grid, 1);
        let at = |x: f32, z: f32| grid.flat(grid.index_of(Vec3::new(x, 0.2, z)).unwrap());
        // in front of the wall: observed; behind it (x = 7 m, at sensor height): not
        // ground 3 m behind the rig, at elevation -10 deg from the PAL (below the ERP strip's -6)
        assert_eq!(
            mask_pal[grid.flat(grid.index_of(Vec3::new(-4.3, 0.2, -0.45)).unwrap())],
            1,
            "PAL band reaches -10 deg"
        );
        for (name, m) in [
            ("lidar", &mask_lidar),
            ("polar camera", &mask_camera),
            ("PAL", &mask_pal),
        ] {
            assert_eq!(m[at(2.0, 0.2)], 1, "{name}: free space in front");
            assert_eq!(m[at(4.1, 0.2)], 1, "{name}: the wall's face");
            assert_eq!(m[at(7.0, 0.2)], 0, "{name}: behind the wall");
            assert_eq!(m[at(9.0, 1.0)], 0, "{name}: further behind");
        }
    }
}
