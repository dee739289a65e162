//! Model config files (configs/model-tiny.toml, configs/model-paper.toml):
//! `[model]`, the architecture (kennel_model::voxelhound::VoxelHoundConfig),
//! and `[train]`, the optimisation. Unknown keys and out-of-range values are
//! errors naming the file and the key.

use anyhow::{bail, Context, Result};
use kennel_model::voxelhound::VoxelHoundConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    Constant,
    Cosine,
}

/// Which frames of the train split a run learns from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainFrames {
    /// The keyframes the info files list (every `keyframe_stride`-th frame),
    /// as SurroundOcc-style training reads the benchmark's annotated frames:
    /// epochs then count what the paper's do.
    #[default]
    Keyframes,
    /// Every frame: about `keyframe_stride` times the samples, neighbours
    /// 0.1 s apart (more data from a small synthetic set; needs an occ file
    /// for every frame, which kennel writes and real keyframe-only data lacks).
    All,
}

/// `[train]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Stop after this many optimiser steps, or after this many epochs (one of the two).
    #[serde(default)]
    pub steps: Option<u64>,
    #[serde(default)]
    pub epochs: Option<u32>,
    pub batch: usize,
    /// AdamW (paper: 4e-4, weight decay 0.01).
    pub lr: f64,
    pub weight_decay: f64,
    pub schedule: Schedule,
    pub warmup_steps: u64,
    /// Image scale relative to the sensor resolution (1 = full, 0.125 = 1/8).
    pub image_scale: f64,
    /// A seeded mirror of each sample about the LiDAR's x-z plane (images
    /// flipped left-right, LiDAR points and labels y -> -y, the image
    /// features splatted along their own rays: `src/train/preprocess.rs`) and a brightness
    /// gain in 0.8..1.2.
    pub augment: bool,
    pub seed: u64,
    /// "keyframes" (default) or "all" (see [`TrainFrames`]).
    #[serde(default)]
    pub frames: TrainFrames,
}

/// A model config file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    pub model: VoxelHoundConfig,
    pub train: TrainConfig,
}

impl ModelFile {
    /// Reads and checks a model config file.
    pub fn load(path: &Path) -> Result<ModelFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses and checks config text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<ModelFile> {
        let f: ModelFile = toml::from_str(text)
            .map_err(|e| anyhow::anyhow!(crate::config::one_line_toml_error(&e, text, origin)))?;
        f.check(origin)?;
        Ok(f)
    }

    fn check(&self, origin: &str) -> Result<()> {
        let m = &self.model;
        let t = &self.train;
        let rule = |ok: bool, key: &str, why: &str| -> Result<()> {
            if !ok {
                bail!("{origin}: {key}: {why}");
            }
            Ok(())
        };
        if let Err(e) = m.subset() {
            bail!("{origin}: model.modalities: {e}");
        }
        // every width and channel count: a zero one builds layers burn
        // cannot initialize
        for (value, key) in [
            (m.image_width, "model.image_width"),
            (m.image_channels, "model.image_channels"),
            (m.image_bev_channels, "model.image_bev_channels"),
            (m.lidar_width, "model.lidar_width"),
            (m.fused_channels, "model.fused_channels"),
            (m.prompt_dim, "model.prompt_dim"),
            (m.bev_width, "model.bev_width"),
        ] {
            rule(value > 0, key, "must be positive")?;
        }
        rule(
            !m.vjc || m.vjc_hidden > 0,
            "model.vjc_hidden",
            "must be positive when vjc is on",
        )?;
        rule(
            m.image_blocks >= 1,
            "model.image_blocks",
            "must be at least 1",
        )?;
        rule(m.depth_bins >= 1, "model.depth_bins", "must be at least 1")?;
        rule(
            m.depth_min_m > 0.0 && m.depth_max_m > m.depth_min_m,
            "model.depth_max_m",
            "needs 0 < depth_min_m < depth_max_m",
        )?;
        rule(
            [1, 2, 4, 8].contains(&m.lidar_stride),
            "model.lidar_stride",
            "must be 1, 2, 4 or 8",
        )?;
        rule(
            (m.lidar_voxel_m * m.lidar_stride as f32 - kennel_model::grid::VOXEL_M).abs() < 1e-4,
            "model.lidar_voxel_m",
            "lidar_voxel_m x lidar_stride must be the 0.4 m label voxel (64 x 64 BEV)",
        )?;
        rule(
            m.heads > 0 && m.fused_channels % m.heads == 0,
            "model.heads",
            "must divide fused_channels",
        )?;
        rule(
            t.steps.is_some() != t.epochs.is_some(),
            "train.steps",
            "give either train.steps or train.epochs",
        )?;
        rule(t.batch >= 1, "train.batch", "must be at least 1")?;
        rule(t.lr > 0.0 && t.lr < 1.0, "train.lr", "must be in (0, 1)")?;
        rule(
            (0.0..1.0).contains(&t.weight_decay),
            "train.weight_decay",
            "must be in [0, 1)",
        )?;
        rule(
            t.image_scale > 0.0 && t.image_scale <= 1.0,
            "train.image_scale",
            "must be in (0, 1]",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str = include_str!("../configs/model-tiny.toml");
    const PAPER: &str = include_str!("../configs/model-paper.toml");

    #[test]
    fn the_shipped_model_configs_parse_and_build() {
        let tiny = ModelFile::parse(TINY, "model-tiny.toml").unwrap();
        let paper = ModelFile::parse(PAPER, "model-paper.toml").unwrap();
        assert_eq!(paper.model.vjc_hidden, 64);
        assert_eq!((paper.model.prompt_dim, paper.model.heads), (8, 8));
        assert_eq!((paper.train.lr, paper.train.weight_decay), (4e-4, 0.01));
        assert_eq!(paper.train.epochs, Some(48));
        let d = kennel_model::burn::prelude::Device::flex();
        tiny.model.init(&d).unwrap();
        // the shipped tiny file is the model crate's tiny config (benchmarks use that)
        assert_eq!(tiny.model, VoxelHoundConfig::tiny("C+L"));
        // round trip through TOML
        let again = ModelFile::parse(&toml::to_string(&tiny).unwrap(), "again").unwrap();
        assert_eq!(again, tiny);
    }

    #[test]
    fn bad_model_configs_name_the_key() {
        let cases = [
            (TINY.replace("heads = 8", "heads = 5"), "model.heads"),
            (TINY.replace("\"C+L\"", "\"C+Q\""), "model.modalities"),
            (
                TINY.replace("lidar_stride = 1", "lidar_stride = 2"),
                "model.lidar_voxel_m",
            ),
            (
                TINY.replace("steps = 300", "steps = 300\nepochs = 3"),
                "train.steps",
            ),
            (TINY.replace("seed = 0", "seed = 0\nwobble = 1"), "wobble"),
        ];
        let mut cases = cases.to_vec();
        for key in [
            "image_channels",
            "image_bev_channels",
            "lidar_width",
            "fused_channels",
            "prompt_dim",
            "bev_width",
        ] {
            let line = TINY
                .lines()
                .find(|l| l.starts_with(&format!("{key} =")))
                .unwrap_or_else(|| panic!("{key} in the tiny config"));
            let zero = TINY.replace(line, &format!("{key} = 0"));
            cases.push((zero, key));
        }
        for (text, key) in cases {
            let e = ModelFile::parse(&text, "m.toml").unwrap_err().to_string();
            assert!(e.contains(key) && e.starts_with("m.toml"), "{key}: {e}");
            // the key itself, not a neighbour's
            assert!(
                e.contains(&format!("{key}:")) || key == "wobble",
                "{key}: {e}"
            );
            // one line, without toml's source excerpt
            assert!(!e.contains('\n') && !e.contains(" | "), "{key}: {e}");
        }
        // parse errors name the file's line and the key
        let unknown = TINY.replacen("[model]", "[model]\nfoo = 1", 1);
        let e = ModelFile::parse(&unknown, "m.toml")
            .unwrap_err()
            .to_string();
        let line = TINY.lines().position(|l| l == "[model]").unwrap() + 2;
        assert!(e.starts_with(&format!("m.toml:{line}: ")), "{e}");
        assert!(e.contains("`foo`") && !e.contains(" | "), "{e}");
        let missing = TINY.replace(
            TINY.lines()
                .find(|l| l.starts_with("image_width ="))
                .unwrap(),
            "",
        );
        let e = ModelFile::parse(&missing, "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("image_width") && !e.contains(" | "), "{e}");
    }
}
