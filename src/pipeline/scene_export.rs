//! `kennel scene export`: the world of a dataset's sequence at a frame's time,
//! or a fresh scene at a time, as a glTF 2.0 binary (.glb).

use super::frame::FRAME_PERIOD_S;
use super::sequence::{episode_config, operator_behind, scene_of};
use crate::dataset::index::dataset_config;
use anyhow::{bail, Context, Result};
use kennel_scenes::gltf_export::export_glb;
use kennel_scenes::{Lighting, Scene, SceneType};
use kennel_sim::Episode;
use std::path::Path;

/// What to export.
#[derive(Debug, Clone)]
pub enum ExportSource {
    /// Sequence (name or index) and frame of an existing dataset.
    Dataset {
        dir: std::path::PathBuf,
        sequence: String,
        frame: u32,
    },
    /// A freshly generated scene at time `time_s`.
    Fresh {
        scene: SceneType,
        lighting: Lighting,
        seed: u64,
        time_s: f64,
    },
}

/// Writes the GLB; returns the number of bytes.
pub fn export(src: &ExportSource, out: &Path) -> Result<usize> {
    let glb = match src {
        ExportSource::Dataset {
            dir,
            sequence,
            frame,
        } => {
            let cfg = dataset_config(dir)?;
            let i = match sequence.parse::<u32>() {
                Ok(i) if i < cfg.dataset.sequences => i,
                _ => {
                    match (0..cfg.dataset.sequences).find(|&i| cfg.sequence_name(i) == *sequence) {
                        Some(i) => i,
                        None => bail!("no sequence '{sequence}' in {}", dir.display()),
                    }
                }
            };
            if *frame >= cfg.dataset.frames {
                bail!(
                    "frame {frame} out of range: sequence {} has {} frames",
                    cfg.sequence_name(i),
                    cfg.dataset.frames
                );
            }
            let mut scene = scene_of(&cfg, i)?;
            let episode =
                Episode::simulate(&scene, &episode_config(&cfg), cfg.dataset.seed, i as u64)
                    .with_context(|| format!("sequence {}", cfg.sequence_name(i)))?;
            scene.actors.push(operator_behind(&scene, &episode));
            export_glb(&scene.at(*frame as f64 * FRAME_PERIOD_S))
        }
        ExportSource::Fresh {
            scene,
            lighting,
            seed,
            time_s,
        } => {
            if !(time_s.is_finite() && *time_s >= 0.0) {
                bail!("--time must be a non-negative number of seconds, got {time_s}");
            }
            let s = Scene::generate(*scene, *lighting, *seed)?;
            export_glb(&s.at(*time_s))
        }
    };
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = out
        .file_name()
        .context("output needs a file name")?
        .to_string_lossy()
        .to_string();
    crate::dataset::atomic::write_atomic(parent, &name, &glb)?;
    Ok(glb.len())
}
