//! VoxelHound assembled (RIG.md): per image modality encoder -> VJC -> LSS view
//! transform; the LiDAR branch; fusion by MIPF (with LiDAR) or concatenation;
//! SECOND-FPN BEV encoder; occupancy head. Modality subsets as in the paper's
//! table: C, C+T, C+P, C+T+P, C+L, C+L+T+P (C = the PAL camera's ERP strip,
//! T thermal, P polarization, L LiDAR).

use crate::bev::{BevEncoder, BevEncoderConfig};
use crate::encoder::{Encoder, EncoderConfig};
use crate::lidar::{LidarEncoder, LidarEncoderConfig};
use crate::mipf::{Mipf, MipfConfig};
use crate::view::{LiftSplat, LiftSplatConfig, SplatIndex};
use crate::vjc::{Vjc, VjcConfig};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

/// One input modality.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Modality {
    /// The PAL camera's ERP strip (RGB).
    C,
    /// Thermal (one channel).
    T,
    /// Polarization: the four angle images (four channels).
    P,
    /// LiDAR.
    L,
}

impl Modality {
    /// Input channels of an image modality.
    pub fn image_channels(self) -> usize {
        match self {
            Modality::C => 3,
            Modality::T => 1,
            Modality::P => 4,
            Modality::L => 0,
        }
    }
}

/// Parses "C+L+T+P" (any order, each at most once, C required as in the paper).
pub fn parse_modalities(s: &str) -> Result<Vec<Modality>, String> {
    let mut out = Vec::new();
    for part in s.split('+') {
        let m = match part.trim() {
            "C" => Modality::C,
            "T" => Modality::T,
            "P" => Modality::P,
            "L" => Modality::L,
            other => return Err(format!("unknown modality '{other}' (C, T, P, L)")),
        };
        if out.contains(&m) {
            return Err(format!("modality {m:?} twice in '{s}'"));
        }
        out.push(m);
    }
    if !out.contains(&Modality::C) {
        return Err(format!("'{s}': every subset of the paper includes C"));
    }
    // canonical order: images C, T, P, then L
    out.sort_by_key(|m| *m as u8);
    Ok(out)
}

/// How the LiDAR and image BEV maps are fused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fusion {
    Mipf,
    Concat,
}

/// The model's configuration (the `[model]` table of a model config file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VoxelHoundConfig {
    /// Modality subset, e.g. "C+L+T+P".
    pub modalities: String,
    /// Image encoder: first-stage width (ResNet-18: 64), blocks per stage (2),
    /// FPN channels.
    pub image_width: usize,
    pub image_blocks: usize,
    pub image_channels: usize,
    /// VJC on the image branches, and its hidden width (paper: 64).
    pub vjc: bool,
    pub vjc_hidden: usize,
    /// LSS depth bins and their range (m), BEV channels per image modality.
    pub depth_bins: usize,
    pub depth_min_m: f32,
    pub depth_max_m: f32,
    pub image_bev_channels: usize,
    /// LiDAR voxel edge (m), 3-D encoder stride and width.
    pub lidar_voxel_m: f32,
    pub lidar_stride: usize,
    pub lidar_width: usize,
    /// Fusion (with LiDAR): "mipf" or "concat"; MIPF width, prompt dim, heads.
    pub fusion: Fusion,
    pub fused_channels: usize,
    pub prompt_dim: usize,
    pub heads: usize,
    /// BEV encoder width and extra layers per stage.
    pub bev_width: usize,
    pub bev_layers: usize,
}

/// One image branch.
#[derive(Module, Debug)]
pub struct ImageBranch {
    encoder: Encoder,
    vjc: Option<Vjc>,
    view: LiftSplat,
}

/// The model.
#[derive(Module, Debug)]
pub struct VoxelHound {
    images: Vec<ImageBranch>,
    lidar: Option<LidarEncoder>,
    mipf: Option<Mipf>,
    bev: BevEncoder,
}

/// One batch of inputs: the image modalities in the config's order (C, T, P)
/// and the voxelised LiDAR (B, 4, Z, X, Y) when the subset has L.
#[derive(Clone, Debug)]
pub struct Inputs {
    pub images: Vec<Tensor<4>>,
    pub lidar: Option<Tensor<5>>,
    /// Per sample: its scene is mirrored y -> -y (images flipped, points and
    /// labels mirrored; see [`LiftSplat::forward_mirrored`]). Empty: none is.
    pub mirrored: Vec<bool>,
}

/// The model's outputs: logits (B, 13, 64, 64, 16) and, per image branch, the
/// VJC offsets in feature rows (B) (zeros when VJC is off).
#[derive(Clone, Debug)]
pub struct Outputs {
    pub logits: Tensor<5>,
    pub vjc_rows: Vec<Tensor<1>>,
}

impl VoxelHoundConfig {
    /// The tiny config (configs/model-tiny.toml holds the same values).
    pub fn tiny(modalities: &str) -> VoxelHoundConfig {
        VoxelHoundConfig {
            modalities: modalities.into(),
            image_width: 8,
            image_blocks: 1,
            image_channels: 16,
            vjc: true,
            vjc_hidden: 16,
            depth_bins: 8,
            depth_min_m: 1.0,
            depth_max_m: 18.0,
            image_bev_channels: 8,
            lidar_voxel_m: 0.4,
            lidar_stride: 1,
            lidar_width: 4,
            fusion: Fusion::Mipf,
            fused_channels: 16,
            prompt_dim: 8,
            heads: 8,
            bev_width: 16,
            bev_layers: 1,
        }
    }

    /// The modality subset.
    pub fn subset(&self) -> Result<Vec<Modality>, String> {
        parse_modalities(&self.modalities)
    }

    /// The LiDAR grid's height in voxels for the configured voxel size.
    pub fn lidar_z(&self) -> usize {
        (crate::grid::GRID_Z as f32 * crate::grid::VOXEL_M / self.lidar_voxel_m).round() as usize
    }

    pub fn init(&self, device: &Device) -> Result<VoxelHound, String> {
        let subset = self.subset()?;
        let image_mods: Vec<Modality> = subset
            .iter()
            .copied()
            .filter(|m| *m != Modality::L)
            .collect();
        let has_lidar = subset.contains(&Modality::L);
        let images = image_mods
            .iter()
            .map(|m| ImageBranch {
                encoder: EncoderConfig::new(m.image_channels())
                    .with_width(self.image_width)
                    .with_blocks(self.image_blocks)
                    .with_out_channels(self.image_channels)
                    .init(device),
                vjc: self.vjc.then(|| {
                    VjcConfig::new(self.image_channels)
                        .with_hidden(self.vjc_hidden)
                        .init(device)
                }),
                view: LiftSplatConfig::new(
                    self.image_channels,
                    self.image_bev_channels,
                    self.depth_bins,
                )
                .init(device),
            })
            .collect();
        let image_bev = self.image_bev_channels * image_mods.len();
        let (lidar, mipf, bev_in) = if has_lidar {
            let enc = LidarEncoderConfig::new()
                .with_voxel_m(self.lidar_voxel_m)
                .with_stride(self.lidar_stride)
                .with_width(self.lidar_width)
                .init(device);
            let lidar_bev = enc.bev_channels(self.lidar_z());
            match self.fusion {
                Fusion::Mipf => (
                    Some(enc),
                    Some(
                        MipfConfig::new(
                            lidar_bev,
                            vec![self.image_bev_channels; image_mods.len()],
                            self.fused_channels,
                        )
                        .with_prompt_dim(self.prompt_dim)
                        .with_heads(self.heads)
                        .init(device),
                    ),
                    self.fused_channels,
                ),
                Fusion::Concat => (Some(enc), None, lidar_bev + image_bev),
            }
        } else {
            (None, None, image_bev)
        };
        Ok(VoxelHound {
            images,
            lidar,
            mipf,
            bev: BevEncoderConfig::new(bev_in)
                .with_width(self.bev_width)
                .with_layers(self.bev_layers)
                .init(device),
        })
    }
}

impl VoxelHound {
    /// The same model with VJC switched off in every image branch (its weights
    /// dropped): the features go to the view transform unshifted and the
    /// reported offsets are zero. For evaluating a VJC-trained checkpoint with
    /// and without the compensation.
    pub fn without_vjc(mut self) -> VoxelHound {
        for b in &mut self.images {
            b.vjc = None;
        }
        self
    }

    /// True when some image branch applies VJC.
    pub fn has_vjc(&self) -> bool {
        self.images.iter().any(|b| b.vjc.is_some())
    }

    /// Runs the model; `splats` holds each image branch's splat index (built
    /// from its rays at its feature size).
    pub fn forward(&self, inputs: Inputs, splats: &[SplatIndex]) -> Outputs {
        let Inputs {
            images,
            lidar,
            mirrored,
        } = inputs;
        assert_eq!(
            images.len(),
            self.images.len(),
            "one image per image branch"
        );
        assert_eq!(
            splats.len(),
            self.images.len(),
            "one splat index per image branch"
        );
        let mut bevs = Vec::new();
        let mut vjc_rows = Vec::new();
        for ((branch, image), splat) in self.images.iter().zip(images).zip(splats) {
            let b = image.dims()[0];
            let f = branch.encoder.forward(image);
            let f = match &branch.vjc {
                Some(v) => {
                    let (f, rows) = v.forward(f);
                    vjc_rows.push(rows);
                    f
                }
                None => {
                    vjc_rows.push(Tensor::zeros([b], &f.device()));
                    f
                }
            };
            bevs.push(branch.view.forward_mirrored(f, splat, &mirrored));
        }
        let fused = match (&self.lidar, lidar) {
            (Some(enc), Some(voxels)) => {
                let l = enc.forward(voxels);
                match &self.mipf {
                    Some(m) => m.forward(l, bevs),
                    None => Tensor::cat([vec![l], bevs].concat(), 1),
                }
            }
            (None, _) => Tensor::cat(bevs, 1),
            (Some(_), None) => panic!("the subset has L but no LiDAR voxels were given"),
        };
        Outputs {
            logits: self.bev.forward(fused),
            vjc_rows,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::{depth_bins_m, fan_rays, RayTable};

    fn tiny(modalities: &str) -> VoxelHoundConfig {
        VoxelHoundConfig::tiny(modalities)
    }

    /// Horizontal rays fanning round the LiDAR, one per feature column.
    fn fan(h: usize, w: usize) -> RayTable {
        fan_rays(h, w)
    }

    #[test]
    fn every_subset_of_the_paper_runs_and_gives_the_label_grid() {
        let _draws = crate::test_rng::seeded(15);
        let d = Device::flex();
        for subset in ["C", "C+T", "C+P", "C+T+P", "C+L", "C+L+T+P"] {
            for fusion in [Fusion::Mipf, Fusion::Concat] {
                let cfg = VoxelHoundConfig {
                    fusion,
                    ..tiny(subset)
                };
                let model = cfg.init(&d).unwrap();
                let mods = cfg.subset().unwrap();
                let images: Vec<Tensor<4>> = mods
                    .iter()
                    .filter(|m| **m != Modality::L)
                    .map(|m| Tensor::ones([1, m.image_channels(), 32, 64], &d))
                    .collect();
                let bins = depth_bins_m(cfg.depth_min_m, cfg.depth_max_m, cfg.depth_bins);
                let splats: Vec<SplatIndex> = images
                    .iter()
                    .map(|_| SplatIndex::new(&fan(4, 8), &bins))
                    .collect();
                let lidar = mods
                    .contains(&Modality::L)
                    .then(|| Tensor::<5>::zeros([1, 4, 16, 64, 64], &d));
                let out = model.forward(
                    Inputs {
                        images,
                        lidar,
                        mirrored: Vec::new(),
                    },
                    &splats,
                );
                assert_eq!(out.logits.dims(), [1, 13, 64, 64, 16], "{subset}");
                assert_eq!(
                    out.vjc_rows.len(),
                    mods.len() - mods.contains(&Modality::L) as usize
                );
            }
        }
        assert!(parse_modalities("C+X").is_err());
        assert!(parse_modalities("C+C").is_err());
        assert!(parse_modalities("L+T").is_err());
        assert_eq!(
            parse_modalities("L+P+C").unwrap(),
            vec![Modality::C, Modality::P, Modality::L]
        );
    }

    #[test]
    fn without_vjc_reports_zero_offsets_and_drops_a_trained_shift() {
        let _draws = crate::test_rng::seeded(16);
        let d = Device::flex();
        let cfg = tiny("C");
        let model = cfg.init(&d).unwrap();
        assert!(model.has_vjc());
        let bins = depth_bins_m(cfg.depth_min_m, cfg.depth_max_m, cfg.depth_bins);
        let splats = vec![SplatIndex::new(&fan(4, 8), &bins)];
        let image = Tensor::<1>::from_floats(
            (0..3 * 32 * 64)
                .map(|i| ((i / 64) % 32) as f32 / 8.0 - 2.0)
                .collect::<Vec<_>>()
                .as_slice(),
            &d,
        )
        .reshape([1, 3, 32, 64]);
        let run = |m: &VoxelHound| {
            let out = m.forward(
                Inputs {
                    images: vec![image.clone()],
                    lidar: None,
                    mirrored: Vec::new(),
                },
                &splats,
            );
            let rows = out.vjc_rows[0].clone().into_scalar::<f32>();
            let logits: Vec<f32> = out
                .logits
                .into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .unwrap();
            (rows, logits)
        };
        let (rows_on, logits_on) = run(&model);
        let plain = model.without_vjc();
        assert!(!plain.has_vjc());
        let (rows_off, logits_off) = run(&plain);
        assert_eq!(rows_off, 0.0);
        // the regression starts at zero, so a fresh VJC is the identity: the
        // same logits with and without it
        assert_eq!(rows_on, 0.0);
        assert_eq!(logits_on, logits_off);

        // a few AdamW steps move the regression off zero; then dropping VJC
        // changes the logits
        use crate::losses::total_loss;
        use burn::optim::{AdamWConfig, GradientsParams};
        let da = Device::flex().autodiff();
        let mut m = cfg.init(&da).unwrap();
        let image_a = Tensor::<4>::from_data(image.to_data(), &da);
        let mut l = vec![0i64; 64 * 64 * 16];
        for c in l.iter_mut().step_by(16) {
            *c = 7;
        }
        let labels = Tensor::<1, Int>::from_ints(l.as_slice(), &da).reshape([1, 64, 64, 16]);
        let mut opt = AdamWConfig::new().init();
        for _ in 0..3 {
            let out = m.forward(
                Inputs {
                    images: vec![image_a.clone()],
                    lidar: None,
                    mirrored: Vec::new(),
                },
                &splats,
            );
            let loss = total_loss(out.logits, labels.clone());
            let grads = GradientsParams::from_grads(loss.backward(), &m);
            m = opt.step(1e-2, m, grads);
        }
        let trained = m.valid();
        let (rows_on, logits_on) = run(&trained);
        let (rows_off, logits_off) = run(&trained.without_vjc());
        assert!(rows_on.abs() > 1e-4, "{rows_on}");
        assert_eq!(rows_off, 0.0);
        let diff = logits_on
            .iter()
            .zip(&logits_off)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            diff > 1e-5,
            "largest logit change {diff} for an offset of {rows_on} rows"
        );
    }

    #[test]
    fn adamw_steps_fit_one_sample() {
        let _draws = crate::test_rng::seeded(17);
        use crate::losses::total_loss;
        use burn::optim::{AdamWConfig, GradientsParams};
        let d = Device::flex().autodiff();
        let cfg = tiny("C+L");
        let mut model = cfg.init(&d).unwrap();
        let bins = depth_bins_m(cfg.depth_min_m, cfg.depth_max_m, cfg.depth_bins);
        let splats = vec![SplatIndex::new(&fan(4, 8), &bins)];
        let image = Tensor::<4>::random([1, 3, 32, 64], burn::tensor::Distribution::Default, &d);
        let lidar =
            Tensor::<5>::random([1, 4, 16, 64, 64], burn::tensor::Distribution::Default, &d);
        // labels: ground (class 7) in the lowest layer, a car (class 3) block,
        // free above, a patch ignored
        let mut l = vec![0i64; 64 * 64 * 16];
        for x in 0..64 {
            for y in 0..64 {
                let c = (x * 64 + y) * 16;
                l[c] = 7;
                if (20..30).contains(&x) && (30..36).contains(&y) {
                    l[c + 1] = 3;
                    l[c + 2] = 3;
                }
                if x < 4 {
                    l[c + 5] = 255;
                }
            }
        }
        let labels = Tensor::<1, Int>::from_ints(l.as_slice(), &d).reshape([1, 64, 64, 16]);
        let mut opt = AdamWConfig::new().with_weight_decay(0.01).init();
        let mut losses = Vec::new();
        for _ in 0..12 {
            let out = model.forward(
                Inputs {
                    images: vec![image.clone()],
                    lidar: Some(lidar.clone()),
                    mirrored: Vec::new(),
                },
                &splats,
            );
            let loss = total_loss(out.logits, labels.clone());
            losses.push(loss.clone().into_scalar::<f32>());
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = opt.step(4e-3, model, grads);
        }
        // the loss falls at every step on a sample it sees again and again
        // (measured: 14.7 -> 9.2 over 12 steps)
        assert!(losses.windows(2).all(|w| w[1] < w[0]), "{losses:?}");
        assert!(losses[11] < 0.7 * losses[0], "{losses:?}");
    }
}
