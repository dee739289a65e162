//! One frame: LiDAR sweep, the three cameras, occupancy and masks, encoded
//! into the contract's files and written atomically.

use super::poses::PoseSource;
use super::timing::{timed, StageTimes};
use crate::config::{Config, ImageFormat};
use crate::dataset::atomic::{write_atomic, FileRecord};
use crate::dataset::encode;
use crate::dataset::layout::frame_file;
use anyhow::Result;
use glam::{Affine3A, Vec3};
use kennel_render::gbuffer::GBuffer;
use kennel_render::lidar::LidarPoint;
use kennel_render::SensorSuite;
use kennel_scenes::occupancy::dda::mark_segment;
use kennel_scenes::occupancy::protocol::{sparse_rows, AggregatedCloud, EgoBox};
use kennel_scenes::occupancy::voxelize::voxelize_world;
use kennel_scenes::occupancy::GridSpec;
use kennel_scenes::rng::{derive_seed, purpose};
use kennel_scenes::Scene;
use std::path::Path;

/// Frame period (s): PanoMMOcc is recorded at 10 Hz.
pub const FRAME_PERIOD_S: f64 = 0.1;
/// Length of camera mask rays without a return (m).
const SKY_RAY_M: f32 = 40.0;

/// Everything a frame needs that is shared by all frames of a sequence.
#[derive(Debug)]
pub struct SequenceShared<'a> {
    pub cfg: &'a Config,
    pub out: &'a Path,
    pub seq_index: u32,
    pub seq_name: &'a str,
    pub scene: &'a Scene,
    pub poses: PoseSource<'a>,
    pub suite: &'a SensorSuite,
    pub grid: GridSpec,
    pub cloud: &'a AggregatedCloud,
}

/// The LiDAR sweep of frame `k`.
pub fn lidar_of(sh: &SequenceShared, k: u32) -> Vec<LidarPoint> {
    lidar_sweep(sh.cfg, sh.seq_index, sh.scene, &sh.poses, sh.suite, k)
}

/// The LiDAR sweep of frame `k` of sequence `seq_index` (noise keyed by seed and sequence).
pub fn lidar_sweep(
    cfg: &Config,
    seq_index: u32,
    scene: &Scene,
    poses: &PoseSource,
    suite: &SensorSuite,
    k: u32,
) -> Vec<LidarPoint> {
    let t = k as f64 * FRAME_PERIOD_S;
    let key = derive_seed(
        cfg.dataset.seed,
        &[seq_index as u64, purpose("lidar-noise")],
    );
    let pose = |tt: f64| poses.world_from_lidar(tt);
    suite.scan_lidar(scene, k as u64, t, &pose, key)
}

/// The paths of all files of frame `k`, relative to OUT.
pub fn frame_paths(cfg: &Config, seq: &str, k: u32) -> Vec<String> {
    crate::dataset::layout::frame_channels(cfg.dataset.pal_format.ext())
        .iter()
        .map(|(d, e)| frame_file(seq, d, k, e))
        .collect()
}

/// Computes, encodes and writes frame `k`; returns its file records and timings.
pub fn write_frame(sh: &SequenceShared, k: u32) -> Result<(Vec<FileRecord>, StageTimes)> {
    let mut tm = StageTimes::default();
    let cfg = sh.cfg;
    let t = k as f64 * FRAME_PERIOD_S;
    let tc = t + cfg.rig.camera_latency_s;
    let frame_key = derive_seed(
        cfg.dataset.seed,
        &[sh.seq_index as u64, k as u64, purpose("camera-noise")],
    );
    let sensor_seed = derive_seed(cfg.dataset.seed, &[purpose("thermal-fpn")]);
    let rig = sh.poses.rig;
    let wl_cam = sh.poses.world_from_lidar(tc);
    let world_from_pal = wl_cam * rig.pal.lidar_from_camera();
    let world_from_thermal = wl_cam * rig.thermal.lidar_from_camera();
    let world_from_polar = wl_cam * rig.polar.lidar_from_camera();

    // the world at the camera capture time (actors placed there)
    let world_c = sh.scene.at(tc);
    let points = timed(&mut tm.lidar_ms, || lidar_of(sh, k));
    let pal = timed(&mut tm.pal_ms, || {
        sh.suite.render_pal(&world_c, &world_from_pal, frame_key)
    });
    let (thermal, tg) = timed(&mut tm.thermal_ms, || {
        sh.suite
            .render_thermal(&world_c, &world_from_thermal, sensor_seed, frame_key)
    });
    let (polar_rgba, pg) = timed(&mut tm.polar_ms, || {
        sh.suite
            .render_polar(&world_c, &world_from_polar, frame_key)
    });

    let grid = &sh.grid;
    let grid_from_world = sh.poses.grid_from_world(t, cfg.dataset.grid_frame);
    let world_t = sh.scene.at(t);
    let actors_at_t: Vec<(usize, Affine3A)> = world_t
        .placed
        .iter()
        .map(|p| (p.actor, p.world_from_actor))
        .collect();
    let protocol = timed(&mut tm.protocol_ms, || {
        sh.cloud
            .labels_for_frame(&grid_from_world, grid, &EgoBox::default(), &actors_at_t)
    });
    let (oracle, masks) = timed(&mut tm.occupancy_ms, || {
        let oracle = voxelize_world(&world_t, &grid_from_world, grid);
        let mut mask_lidar = vec![0u8; grid.len()];
        for p in &points {
            mark_segment(
                &mut mask_lidar,
                grid,
                grid_from_world.transform_point3(p.world_origin_m),
                grid_from_world.transform_point3(p.world_hit_m),
            );
        }
        let erp_pitch_deg = 360.0 / sh.suite.pal.strip.width as f64;
        let pinhole_pitch_deg = |fx: f64| (1.0 / fx).atan().to_degrees();
        let mask_camera = camera_mask(
            &pal.pano_gbuffer,
            &grid_from_world,
            grid,
            mask_stride(erp_pitch_deg),
        );
        let mask_thermal = camera_mask(
            &tg,
            &grid_from_world,
            grid,
            mask_stride(pinhole_pitch_deg(sh.suite.thermal.fx)),
        );
        let mask_polar = camera_mask(
            &pg,
            &grid_from_world,
            grid,
            mask_stride(pinhole_pitch_deg(sh.suite.polar.fx)),
        );
        (oracle, [mask_lidar, mask_camera, mask_thermal, mask_polar])
    });

    let seq = sh.seq_name;
    let (ow, oh) = (sh.suite.pal.ocam.width, sh.suite.pal.ocam.height);
    let (ew, eh) = (sh.suite.pal.strip.width, sh.suite.pal.strip.height);
    let (tw, th) = (sh.suite.thermal.width, sh.suite.thermal.height);
    let (pw, ph) = (sh.suite.polar.width, sh.suite.polar.height);
    let thermal_axis = kennel_render::pinhole_axis_world(&world_from_thermal);
    let polar_axis = kennel_render::pinhole_axis_world(&world_from_polar);
    let records = timed(&mut tm.encode_write_ms, || -> Result<Vec<FileRecord>> {
        let pal_ext = cfg.dataset.pal_format.ext();
        let enc_rgb = |w: u32, h: u32, rgb: &[u8]| match cfg.dataset.pal_format {
            ImageFormat::Jpg => encode::jpeg_rgb(w, h, rgb, cfg.dataset.jpeg_quality),
            ImageFormat::Png => encode::png_rgb(w, h, rgb),
        };
        let rows: Vec<[f32; 5]> = points
            .iter()
            .map(|p| [p.xyz_m.x, p.xyz_m.y, p.xyz_m.z, p.intensity, p.dt_s])
            .collect();
        let dims = [
            grid.dims[0] as u64,
            grid.dims[1] as u64,
            grid.dims[2] as u64,
        ];
        let occ3d = encode::npz(&[
            ("semantics", encode::npy_u8(&dims, &protocol)?),
            ("semantics_oracle", encode::npy_u8(&dims, &oracle)?),
            ("mask_lidar", encode::npy_u8(&dims, &masks[0])?),
            ("mask_camera", encode::npy_u8(&dims, &masks[1])?),
            ("mask_thermal", encode::npy_u8(&dims, &masks[2])?),
            ("mask_polar", encode::npy_u8(&dims, &masks[3])?),
        ])?;
        // encode in parallel: the big images dominate
        let jobs: Vec<(String, EncodeJob)> = vec![
            (
                frame_file(seq, "pal", k, pal_ext),
                Box::new(|| enc_rgb(ow, oh, &pal.raw_rgb)),
            ),
            (
                frame_file(seq, "pal_erp", k, pal_ext),
                Box::new(|| enc_rgb(ew, eh, &pal.erp_rgb)),
            ),
            (
                frame_file(seq, "thermal", k, "png"),
                Box::new(|| encode::png_gray8(tw, th, &thermal.agc)),
            ),
            (
                frame_file(seq, "thermal_raw", k, "png"),
                Box::new(|| encode::png_gray16(tw, th, &thermal.raw_ck)),
            ),
            (
                frame_file(seq, "polar", k, "png"),
                Box::new(|| encode::png_rgba(pw, ph, &polar_rgba)),
            ),
            (
                frame_file(seq, "lidar", k, "bin"),
                Box::new(|| Ok(encode::lidar_bin(&rows))),
            ),
            (
                frame_file(seq, "occ", k, "npy"),
                Box::new(|| encode::npy_i64_rows(&sparse_rows(&protocol, grid))),
            ),
            (
                frame_file(seq, "occ3d", k, "npz"),
                Box::new(|| Ok(occ3d.clone())),
            ),
            (
                frame_file(seq, "gt/pal_erp_semantic", k, "png"),
                Box::new(|| {
                    encode::png_gray8(
                        ew,
                        eh,
                        &kennel_render::gbuffer::class_image(pal.erp_samples()),
                    )
                }),
            ),
            (
                frame_file(seq, "gt/pal_erp_depth", k, "png"),
                Box::new(|| {
                    encode::png_gray16(
                        ew,
                        eh,
                        &kennel_render::gbuffer::depth_mm_image(pal.erp_samples(), None),
                    )
                }),
            ),
            (
                frame_file(seq, "gt/pal_erp_instance", k, "png"),
                Box::new(|| {
                    encode::png_gray16(
                        ew,
                        eh,
                        &kennel_render::gbuffer::instance_image(pal.erp_samples()),
                    )
                }),
            ),
            (
                frame_file(seq, "gt/thermal_semantic", k, "png"),
                Box::new(|| encode::png_gray8(tw, th, &tg.class_image())),
            ),
            (
                frame_file(seq, "gt/thermal_depth", k, "png"),
                Box::new(|| encode::png_gray16(tw, th, &tg.depth_mm_image(Some(thermal_axis)))),
            ),
            (
                frame_file(seq, "gt/thermal_instance", k, "png"),
                Box::new(|| encode::png_gray16(tw, th, &tg.instance_image())),
            ),
            (
                frame_file(seq, "gt/polar_semantic", k, "png"),
                Box::new(|| encode::png_gray8(pw, ph, &pg.class_image())),
            ),
            (
                frame_file(seq, "gt/polar_depth", k, "png"),
                Box::new(|| encode::png_gray16(pw, ph, &pg.depth_mm_image(Some(polar_axis)))),
            ),
            (
                frame_file(seq, "gt/polar_instance", k, "png"),
                Box::new(|| encode::png_gray16(pw, ph, &pg.instance_image())),
            ),
        ];
        use rayon::prelude::*;
        jobs.par_iter()
            .map(|(path, job)| write_atomic(sh.out, path, &job()?))
            .collect()
    })?;
    Ok((records, tm))
}

/// One file's encoder, run in parallel with the others.
type EncodeJob<'a> = Box<dyn Fn() -> Result<Vec<u8>> + Sync + 'a>;

/// Angular spacing of the camera rays traced for the visibility masks (deg):
/// 1.1 deg leaves gaps of at most 0.35 m at 18 m, the grid's corner, under a voxel (0.4 m).
pub const MASK_RAY_PITCH_DEG: f64 = 1.1;

/// Pixel stride that gives mask rays about `MASK_RAY_PITCH_DEG` apart.
fn mask_stride(pixel_pitch_deg: f64) -> usize {
    ((MASK_RAY_PITCH_DEG / pixel_pitch_deg).round() as usize).max(1)
}

/// Voxels seen by a camera: DDA along every `stride`-th pixel ray (both axes)
/// up to its hit, or `SKY_RAY_M` for rays without one.
fn camera_mask(g: &GBuffer, grid_from_world: &Affine3A, grid: &GridSpec, stride: usize) -> Vec<u8> {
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
    mask
}

/// The labelled points of one sweep, split as the protocol aggregates them.
#[derive(Debug, Default)]
pub struct SweepLabels {
    /// Static points in the world frame.
    pub static_m: Vec<Vec3>,
    pub static_labels: Vec<u8>,
    /// Per moving actor: its points in its own frame.
    pub actors: std::collections::BTreeMap<usize, (Vec<Vec3>, Vec<u8>)>,
}

/// Labelled points of a sweep (measured positions, labelled with the true
/// class as annotators label real points); actor points moved into the actor's
/// frame at each point's own time. `frame_time_s` is the sweep's frame time.
pub fn labelled_points(points: &[LidarPoint], scene: &Scene, frame_time_s: f64) -> SweepLabels {
    let mut out = SweepLabels::default();
    let terrain = |x: f32, y: f32| scene.terrain_height_m(x, y);
    for p in points {
        // the measured point in the world: along the ray from the sensor origin at its own time
        let world = p.world_origin_m
            + (p.world_hit_m - p.world_origin_m).normalize_or_zero() * p.xyz_m.length();
        match p.actor {
            None => {
                out.static_m.push(world);
                out.static_labels.push(p.class);
            }
            Some(a) => {
                let (world_from_actor, _) =
                    scene.actors[a as usize].placement(frame_time_s + p.dt_s as f64, &terrain);
                let e = out.actors.entry(a as usize).or_default();
                e.0.push(world_from_actor.inverse().transform_point3(world));
                e.1.push(p.class);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_render::lidar::{scan_frame, ScanPattern};
    use kennel_render::rig::Rig;
    use kennel_scenes::lighting::SceneLighting;
    use kennel_scenes::material::ids;
    use kennel_scenes::mesh::{Mesh, Surface};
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
        let mut mask_lidar = vec![0u8; grid.len()];
        for p in &pts {
            mark_segment(&mut mask_lidar, &grid, p.world_origin_m, p.world_hit_m);
        }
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
