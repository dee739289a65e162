//! One frame: LiDAR sweep, the three cameras, occupancy and masks, encoded
//! into the contract's files and written atomically.

use super::camera_truth::{mask_stride, CameraTruth};
use super::lidar_mask::lidar_mask;
use super::poses::PoseSource;
use super::timing::{timed, StageTimes};
use crate::config::{Config, ImageFormat};
use crate::dataset::atomic::{write_atomic, FileRecord};
use crate::dataset::encode;
use crate::dataset::layout::frame_file;
use anyhow::Result;
use glam::{Affine3A, Vec3};
use kennel_render::gbuffer::{GBuffer, GSample};
use kennel_render::lidar::LidarPoint;
use kennel_render::pal::PalImages;
use kennel_render::SensorSuite;
use kennel_scenes::occupancy::protocol::{sparse_rows, AggregatedCloud, EgoBox};
use kennel_scenes::occupancy::voxelize::voxelize_world;
use kennel_scenes::occupancy::GridSpec;
use kennel_scenes::rng::{derive_seed, purpose};
use kennel_scenes::Scene;
use std::path::Path;

/// Frame period (s): PanoMMOcc is recorded at 10 Hz.
pub const FRAME_PERIOD_S: f64 = 0.1;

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

/// Start frames of the LiDAR pattern drawn from: a recording starts anywhere
/// in the sensor's endless pattern (the built-in one turns about -87 deg a
/// frame, the maker's table repeats every 40 frames).
pub const LIDAR_PATTERN_STARTS: u64 = 100_000;

/// The frame of the endless scan pattern that sequence `seq_index`'s frame 0
/// sweeps, drawn from the seed.
pub fn lidar_pattern_start(cfg: &Config, seq_index: u32) -> u64 {
    derive_seed(
        cfg.dataset.seed,
        &[seq_index as u64, purpose("lidar-pattern-start")],
    ) % LIDAR_PATTERN_STARTS
}

/// The LiDAR sweep of frame `k` of sequence `seq_index` (noise keyed by seed
/// and sequence; the pattern from the sequence's start frame on).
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
    let pattern_frame = lidar_pattern_start(cfg, seq_index) + k as u64;
    suite.scan_lidar(scene, pattern_frame, t, &pose, key)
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

    let grid = &sh.grid;
    let grid_from_world = sh.poses.grid_from_world(t, cfg.dataset.grid_frame);
    let thermal_axis = kennel_render::pinhole_axis_world(&world_from_thermal);
    let polar_axis = kennel_render::pinhole_axis_world(&world_from_polar);
    let truth = |samples: &[GSample], depth_along: Option<Vec3>, g: &GBuffer, pitch_deg: f64| {
        let stride = mask_stride(pitch_deg);
        CameraTruth::of(samples, depth_along, g, &grid_from_world, grid, stride)
    };
    let pinhole_pitch_deg = |fx: f64| (1.0 / fx).atan().to_degrees();

    // the world at the camera capture time (actors placed there); each
    // camera's G-buffer is reduced to its ground truth and dropped before
    // the next camera renders
    let world_c = sh.scene.at(tc);
    let points = timed(&mut tm.lidar_ms, || lidar_of(sh, k));
    let pal = timed(&mut tm.pal_ms, || {
        sh.suite.render_pal(&world_c, &world_from_pal, frame_key)
    });
    let pal_truth = timed(&mut tm.camera_truth_ms, || {
        let erp_pitch_deg = 360.0 / sh.suite.pal.strip.width as f64;
        truth(pal.erp_samples(), None, &pal.pano_gbuffer, erp_pitch_deg)
    });
    let PalImages {
        raw_rgb: pal_raw_rgb,
        erp_rgb: pal_erp_rgb,
        pano_gbuffer,
        ..
    } = pal;
    drop(pano_gbuffer);
    let (thermal, tg) = timed(&mut tm.thermal_ms, || {
        sh.suite
            .render_thermal(&world_c, &world_from_thermal, sensor_seed, frame_key)
    });
    let thermal_truth = timed(&mut tm.camera_truth_ms, || {
        let pitch_deg = pinhole_pitch_deg(sh.suite.thermal.fx);
        truth(&tg.samples, Some(thermal_axis), &tg, pitch_deg)
    });
    drop(tg);
    let (polar_rgba, pg) = timed(&mut tm.polar_ms, || {
        sh.suite
            .render_polar(&world_c, &world_from_polar, frame_key)
    });
    let polar_truth = timed(&mut tm.camera_truth_ms, || {
        let pitch_deg = pinhole_pitch_deg(sh.suite.polar.fx);
        truth(&pg.samples, Some(polar_axis), &pg, pitch_deg)
    });
    drop(pg);

    let world_t = sh.scene.at(t);
    let actors_at_t: Vec<(usize, Affine3A)> = world_t
        .placed
        .iter()
        .map(|p| (p.actor, p.world_from_actor))
        .collect();
    let protocol = timed(&mut tm.protocol_ms, || {
        sh.cloud.labels_for_frame(
            &grid_from_world,
            grid,
            &EgoBox::for_mount_yaw(cfg.rig.lidar_mount_yaw_deg),
            &actors_at_t,
        )
    });
    let (oracle, mask_lidar) = timed(&mut tm.occupancy_ms, || {
        let oracle = voxelize_world(&world_t, &grid_from_world, grid);
        let mask_lidar = lidar_mask(&points, &grid_from_world, grid);
        (oracle, mask_lidar)
    });

    let seq = sh.seq_name;
    let (ow, oh) = (sh.suite.pal.ocam.width, sh.suite.pal.ocam.height);
    let (ew, eh) = (sh.suite.pal.strip.width, sh.suite.pal.strip.height);
    let (tw, th) = (sh.suite.thermal.width, sh.suite.thermal.height);
    let (pw, ph) = (sh.suite.polar.width, sh.suite.polar.height);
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
            ("mask_lidar", encode::npy_u8(&dims, &mask_lidar)?),
            ("mask_camera", encode::npy_u8(&dims, &pal_truth.mask)?),
            ("mask_thermal", encode::npy_u8(&dims, &thermal_truth.mask)?),
            ("mask_polar", encode::npy_u8(&dims, &polar_truth.mask)?),
        ])?;
        // encode in parallel: the big images dominate
        let jobs: Vec<(String, EncodeJob)> = vec![
            (
                frame_file(seq, "pal", k, pal_ext),
                Box::new(|| enc_rgb(ow, oh, &pal_raw_rgb)),
            ),
            (
                frame_file(seq, "pal_erp", k, pal_ext),
                Box::new(|| enc_rgb(ew, eh, &pal_erp_rgb)),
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
                Box::new(|| encode::png_gray8(ew, eh, &pal_truth.semantic)),
            ),
            (
                frame_file(seq, "gt/pal_erp_depth", k, "png"),
                Box::new(|| encode::png_gray16(ew, eh, &pal_truth.depth_mm)),
            ),
            (
                frame_file(seq, "gt/pal_erp_instance", k, "png"),
                Box::new(|| encode::png_gray16(ew, eh, &pal_truth.instance)),
            ),
            (
                frame_file(seq, "gt/thermal_semantic", k, "png"),
                Box::new(|| encode::png_gray8(tw, th, &thermal_truth.semantic)),
            ),
            (
                frame_file(seq, "gt/thermal_depth", k, "png"),
                Box::new(|| encode::png_gray16(tw, th, &thermal_truth.depth_mm)),
            ),
            (
                frame_file(seq, "gt/thermal_instance", k, "png"),
                Box::new(|| encode::png_gray16(tw, th, &thermal_truth.instance)),
            ),
            (
                frame_file(seq, "gt/polar_semantic", k, "png"),
                Box::new(|| encode::png_gray8(pw, ph, &polar_truth.semantic)),
            ),
            (
                frame_file(seq, "gt/polar_depth", k, "png"),
                Box::new(|| encode::png_gray16(pw, ph, &polar_truth.depth_mm)),
            ),
            (
                frame_file(seq, "gt/polar_instance", k, "png"),
                Box::new(|| encode::png_gray16(pw, ph, &polar_truth.instance)),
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
    // (the ground the actors are placed on, as WorldAt places them)
    let terrain = |x: f32, y: f32| scene.ground_mesh_height_m(x, y);
    for p in points {
        // the measured point in the world (range and angular noise), as
        // the real protocol aggregates the sensor's points
        let world = p.world_point_m;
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

    #[test]
    fn each_sequence_starts_the_lidar_pattern_elsewhere() {
        let cfg = Config::load(None).unwrap();
        let starts: Vec<u64> = (0..6).map(|i| lidar_pattern_start(&cfg, i)).collect();
        assert!(starts.iter().all(|&s| s < LIDAR_PATTERN_STARTS));
        let distinct: std::collections::BTreeSet<_> = starts.iter().collect();
        assert_eq!(distinct.len(), 6, "{starts:?}");
        // a function of the seed: the same again, another for another seed
        assert_eq!(lidar_pattern_start(&cfg, 3), starts[3]);
        let mut other = cfg.clone();
        other.dataset.seed += 1;
        assert_ne!(lidar_pattern_start(&other, 3), starts[3]);
    }
}
