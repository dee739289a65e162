//! One sequence: scene, walk, the protocol's LiDAR aggregation over the whole
//! sequence, per-sequence files, then the frames (in parallel).

use super::frame::{
    frame_paths, labelled_points, lidar_sweep, write_frame, SequenceShared, FRAME_PERIOD_S,
};
use super::poses::{rotation_of, PoseSource};
use super::timing::StageTimes;
use crate::config::Config;
use crate::dataset::atomic::{write_atomic, FileRecord};
use crate::dataset::journal::{self, Journal};
use crate::dataset::layout::sequence_files;
use crate::dataset::tables::{imu_csv, jitter_csv, poses_csv, trace_csv, JitterRow, PoseRow};
use crate::dataset::{atomic, calib};
use anyhow::{anyhow, Context, Result};
use glam::EulerRot;
use indicatif::ProgressBar;
use kennel_render::rig::Rig;
use kennel_render::SensorSuite;
use kennel_scenes::occupancy::protocol::CloudBuilder;
use kennel_scenes::occupancy::GridSpec;
use kennel_scenes::rng::{derive_seed, purpose};
use kennel_scenes::Scene;
use kennel_sim::{Episode, EpisodeConfig};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

/// What running a sequence did.
#[derive(Debug, Default)]
pub struct SequenceReport {
    pub frames_written: u32,
    pub frames_skipped: u32,
    pub interrupted: bool,
    pub scene_ms: f64,
    pub physics_ms: f64,
    /// LiDAR pre-pass of the protocol labels (whole sequence).
    pub aggregate_ms: f64,
    pub frame_times: Vec<StageTimes>,
    /// Per frame written, the seconds from the start of the frame loop to
    /// the end of its batch (frames run a thread's worth at a time).
    pub frames_done_s: Vec<f64>,
}

/// The rig of a config.
pub fn rig_of(cfg: &Config) -> Rig {
    Rig::panommocc(cfg.rig.lidar_mount_yaw_deg, cfg.rig.camera_latency_s)
}

/// The episode parameters of a config.
pub fn episode_config(cfg: &Config) -> EpisodeConfig {
    cfg.episode()
}

/// The scene of sequence `i` (independent of the jitter, so sweeps share it).
pub fn scene_of(cfg: &Config, i: u32) -> Result<Scene> {
    let seed = derive_seed(cfg.dataset.seed, &[i as u64, purpose("scene")]);
    let t = cfg.scene_of(i);
    let mut scene = Scene::generate(t, cfg.lighting_of(i), seed)
        .map_err(|e| anyhow!("sequence {}: {e}", cfg.sequence_name(i)))?;
    for (k, a) in cfg.scenes.assets.iter().enumerate() {
        if !(a.scene_types.is_empty() || a.scene_types.contains(&t)) || a.count == 0 {
            continue;
        }
        let default_class = a
            .default_class
            .as_deref()
            .and_then(kennel_scenes::gltf_import::class_from_name);
        let asset = kennel_scenes::gltf_import::import_asset(Path::new(&a.file), default_class)
            .map_err(|e| anyhow!("scenes.assets[{k}].file: {e}"))?;
        let mut rng =
            kennel_scenes::rng::stream(cfg.dataset.seed, &[i as u64, purpose("assets"), k as u64]);
        scene.place_asset(&asset, a.count, &mut rng).map_err(|e| {
            anyhow!(
                "scenes.assets[{k}] in sequence {}: {e}",
                cfg.sequence_name(i)
            )
        })?;
    }
    Ok(scene)
}

/// Runs sequence `i` into `out`. With `resume`, frames whose files are all
/// journaled and intact are skipped. `bars`: the sequence's progress bar
/// and the run's, both advanced frame by frame.
pub fn run_sequence(
    cfg: &Config,
    out: &Path,
    i: u32,
    suite: &SensorSuite,
    resume: bool,
    bars: [&ProgressBar; 2],
) -> Result<SequenceReport> {
    let [bar, run_bar] = bars;
    let name = cfg.sequence_name(i);
    let mut rep = SequenceReport::default();
    let t0 = Instant::now();
    let mut scene = scene_of(cfg, i)?;
    rep.scene_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = Instant::now();
    let episode = Episode::simulate(&scene, &episode_config(cfg), cfg.dataset.seed, i as u64)
        .with_context(|| format!("sequence {name}"))?;
    scene.actors.push(operator_behind(&scene, &episode));
    rep.physics_ms = t0.elapsed().as_secs_f64() * 1e3;
    let rig = rig_of(cfg);
    let poses = PoseSource {
        episode: &episode,
        rig: &rig,
    };

    atomic::remove_temp_files(&out.join("sequences").join(&name)).with_context(|| {
        format!(
            "cannot clean {}",
            out.join("sequences").join(&name).display()
        )
    })?;
    let records = if resume {
        journal::read_records(out, &name)
    } else {
        Default::default()
    };
    let journal = Journal::open(out, &name, !resume)?;

    // per-sequence files
    let seq_paths = sequence_files(&name);
    if journal::complete(out, &records, &seq_paths).is_none() {
        let recs = write_sequence_files(cfg, out, &name, suite, &poses)?;
        journal.append(&recs)?;
    }

    // protocol labels need the LiDAR of the whole sequence, aggregated in frame order
    let t0 = Instant::now();
    let grid = GridSpec::default();
    let mut builder = CloudBuilder::default();
    let frames: Vec<u32> = (0..cfg.dataset.frames).collect();
    {
        let pre = PoseSource {
            episode: &episode,
            rig: &rig,
        };
        let mut chunks = Vec::new();
        for chunk in frames.chunks(32) {
            chunks.clear();
            chunks.par_extend(chunk.par_iter().map(|&k| {
                labelled_points(
                    &lidar_sweep(cfg, i, &scene, &pre, suite, k),
                    &scene,
                    k as f64 * FRAME_PERIOD_S,
                )
            }));
            for sweep in &chunks {
                builder.add(&sweep.static_m, &sweep.static_labels);
                for (actor, (pts, labels)) in &sweep.actors {
                    builder.add_actor(*actor, pts, labels);
                }
            }
        }
    }
    let cloud = builder.finish();
    rep.aggregate_ms = t0.elapsed().as_secs_f64() * 1e3;

    let todo: Vec<u32> = frames
        .iter()
        .copied()
        .filter(|&k| journal::complete(out, &records, &frame_paths(cfg, &name, k)).is_none())
        .collect();
    rep.frames_skipped = cfg.dataset.frames - todo.len() as u32;
    bar.set_length(cfg.dataset.frames as u64);
    bar.set_position(rep.frames_skipped as u64);
    run_bar.inc(rep.frames_skipped as u64);
    // the rates count the frames written, not the ones skipped
    bar.reset_eta();
    run_bar.reset_eta();
    let sh = SequenceShared {
        cfg,
        out,
        seq_index: i,
        seq_name: &name,
        scene: &scene,
        poses,
        suite,
        grid,
        cloud: &cloud,
    };
    let width = rayon::current_num_threads().max(1);
    let t_frames = Instant::now();
    for chunk in todo.chunks(width) {
        if super::stop_requested() {
            rep.interrupted = true;
            break;
        }
        let results: Vec<Result<(Vec<FileRecord>, StageTimes)>> =
            chunk.par_iter().map(|&k| write_frame(&sh, k)).collect();
        let done_s = t_frames.elapsed().as_secs_f64();
        for r in results {
            let (recs, tm) = r?;
            rep.frames_done_s.push(done_s);
            journal.append(&recs)?;
            rep.frame_times.push(tm);
            rep.frames_written += 1;
            bar.inc(1);
            run_bar.inc(1);
        }
    }
    drop(journal);
    if !rep.interrupted {
        journal::finalize(out, &name)?;
    }
    Ok(rep)
}

pub use super::operator::{operator_behind, OPERATOR_INSTANCE};

/// calib/*, poses.csv, imu.csv, jitter.csv, trace.csv.
fn write_sequence_files(
    cfg: &Config,
    out: &Path,
    name: &str,
    suite: &SensorSuite,
    poses: &PoseSource,
) -> Result<Vec<FileRecord>> {
    let rig = poses.rig;
    let dir = format!("sequences/{name}/calib");
    let mut recs = calib::calib_files(&suite.pal.ocam, &suite.thermal, &suite.polar, rig)
        .iter()
        .map(|(f, t)| write_atomic(out, &format!("{dir}/{f}"), t.as_bytes()))
        .collect::<Result<Vec<_>>>()?;
    let mut pose_rows = Vec::new();
    let mut jitter_rows = Vec::new();
    for k in 0..cfg.dataset.frames {
        let t = k as f64 * FRAME_PERIOD_S;
        let wl = poses.world_from_lidar(t);
        let s = poses.episode.sample_at(t);
        // the same interpolated pose as the quaternion (sample_at is the nearest trace sample)
        let (_, base_rotation, _, _) = poses.episode.pose_at(t);
        let (yaw, pitch, roll) = base_rotation.to_euler(EulerRot::ZYX);
        pose_rows.push(PoseRow {
            frame: k,
            t_s: t,
            translation_m: wl.translation.into(),
            rotation: rotation_of(&wl),
            roll_deg: roll.to_degrees(),
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
            base_height_m: s.base_height_m,
        });
        let shift = poses.erp_row_shifts(t + cfg.rig.camera_latency_s, &suite.pal.strip);
        jitter_rows.push(JitterRow {
            frame: k,
            d_roll_deg: s.jitter.roll_rad.to_degrees(),
            d_pitch_deg: s.jitter.pitch_rad.to_degrees(),
            d_heave_m: s.jitter.heave_m,
            pal_erp_row_shift_px: shift.centre_px,
            pal_erp_row_shift_mean_px: shift.mean_px,
            pal_erp_row_shift_cos_px: shift.cos_px,
            pal_erp_row_shift_sin_px: shift.sin_px,
        });
    }
    recs.push(write_atomic(
        out,
        &format!("sequences/{name}/poses.csv"),
        poses_csv(&pose_rows).as_bytes(),
    )?);
    recs.push(write_atomic(
        out,
        &format!("sequences/{name}/imu.csv"),
        imu_csv(&poses.episode.imu).as_bytes(),
    )?);
    recs.push(write_atomic(
        out,
        &format!("sequences/{name}/jitter.csv"),
        jitter_csv(&jitter_rows).as_bytes(),
    )?);
    recs.push(write_atomic(
        out,
        &format!("sequences/{name}/trace.csv"),
        trace_csv(&poses.episode.trace).as_bytes(),
    )?);
    Ok(recs)
}
