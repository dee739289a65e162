//! From decoded frames to the model's tensors: the input geometry of a model
//! config on a rig (input sizes, feature sizes, the splat index along each
//! branch's exact rays) and batches of preprocessed samples.

use super::calib::Calibration;
use super::dataset::{RawFrame, Wanted};
use super::preprocess::{
    erp_input, input_size, labels_input, lidar_input, polar_input, polar_input_extent,
    thermal_input, Augment,
};
use crate::dataset::rays::{erp_rays, pinhole_rays};
use anyhow::{bail, Result};
use kennel_model::burn::prelude::*;
use kennel_model::grid::{GRID_XY, GRID_Z};
use kennel_model::lidar::{voxelize, POINT_FEATURES};
use kennel_model::view::{depth_bins_m, SplatIndex};
use kennel_model::voxelhound::{Inputs, Modality, VoxelHoundConfig};
use kennel_render::erp::ErpStrip;

/// The encoder's output stride.
pub const FEATURE_STRIDE: usize = 8;

/// One image branch's geometry.
#[derive(Clone, Debug)]
pub struct Branch {
    pub modality: Modality,
    /// Network input (width, height).
    pub input: (usize, usize),
    /// Feature map (width, height) = input / 8.
    pub features: (usize, usize),
    pub splat: SplatIndex,
}

/// The input geometry of a model on a rig.
#[derive(Clone, Debug)]
pub struct Geometry {
    pub branches: Vec<Branch>,
    pub lidar: bool,
    pub lidar_voxel_m: f32,
}

impl Geometry {
    pub fn new(cfg: &VoxelHoundConfig, image_scale: f64, calib: &Calibration) -> Result<Geometry> {
        let subset = cfg.subset().map_err(anyhow::Error::msg)?;
        let bins = depth_bins_m(cfg.depth_min_m, cfg.depth_max_m, cfg.depth_bins);
        let mut branches = Vec::new();
        for &m in subset.iter().filter(|m| **m != Modality::L) {
            let input = input_size(m, image_scale);
            let features = (input.0 / FEATURE_STRIDE, input.1 / FEATURE_STRIDE);
            let rays = match m {
                Modality::C => erp_rays(&ErpStrip::new(1), &calib.pal, features.0, features.1),
                Modality::T => {
                    pinhole_rays(&calib.thermal_model, &calib.thermal, features.0, features.1)
                }
                Modality::P => pinhole_rays(
                    &polar_input_extent(&calib.polar_model),
                    &calib.polar,
                    features.0,
                    features.1,
                ),
                Modality::L => unreachable!("filtered"),
            };
            branches.push(Branch {
                modality: m,
                input,
                features,
                splat: SplatIndex::new(&rays, &bins),
            });
        }
        Ok(Geometry {
            branches,
            lidar: subset.contains(&Modality::L),
            lidar_voxel_m: cfg.lidar_voxel_m,
        })
    }

    /// The files a frame needs for this geometry.
    pub fn wanted(&self) -> Wanted {
        let has = |m| self.branches.iter().any(|b| b.modality == m);
        Wanted {
            thermal: has(Modality::T),
            polar: has(Modality::P),
            lidar: self.lidar,
            mask: None,
        }
    }

    pub fn splats(&self) -> Vec<SplatIndex> {
        self.branches.iter().map(|b| b.splat.clone()).collect()
    }
}

/// One preprocessed sample (host memory).
#[derive(Clone, Debug)]
pub struct Prepared {
    /// Per image branch, planar (C, H, W).
    pub images: Vec<Vec<f32>>,
    /// The voxelised LiDAR (4, Z, X, Y) and its dims.
    pub lidar: Option<(Vec<f32>, [usize; 3])>,
    /// Dense x-major labels.
    pub labels: Vec<u8>,
    /// The sample is mirrored (its augmentation's mirror).
    pub mirrored: bool,
}

/// Preprocesses a decoded frame for a geometry.
pub fn prepare(raw: &RawFrame, geo: &Geometry, aug: Augment) -> Result<Prepared> {
    let mut images = Vec::new();
    for b in &geo.branches {
        let (w, h) = b.input;
        images.push(match b.modality {
            Modality::C => erp_input(&raw.erp, w, h, aug),
            Modality::T => match &raw.thermal {
                Some(t) => thermal_input(t, w, h, aug),
                None => bail!("{:?}: thermal image not loaded", raw.at),
            },
            Modality::P => match &raw.polar {
                Some(p) => polar_input(p, w, h, aug),
                None => bail!("{:?}: polarization image not loaded", raw.at),
            },
            Modality::L => unreachable!("no image branch for L"),
        });
    }
    let lidar = geo
        .lidar
        .then(|| voxelize(&lidar_input(&raw.lidar, aug), geo.lidar_voxel_m));
    Ok(Prepared {
        images,
        lidar,
        labels: labels_input(&raw.labels, aug),
        mirrored: aug.mirror,
    })
}

/// Stacks prepared samples into the model's inputs and the (B, 64, 64, 16) labels.
pub fn collate(samples: &[Prepared], geo: &Geometry, device: &Device) -> (Inputs, Tensor<4, Int>) {
    let b = samples.len();
    let mut images = Vec::new();
    for (i, br) in geo.branches.iter().enumerate() {
        let (w, h) = br.input;
        let c = br.modality.image_channels();
        let data: Vec<f32> = samples
            .iter()
            .flat_map(|s| s.images[i].iter().copied())
            .collect();
        images.push(Tensor::<1>::from_floats(data.as_slice(), device).reshape([b, c, h, w]));
    }
    let lidar = geo.lidar.then(|| {
        let dims = samples[0].lidar.as_ref().expect("voxelised").1;
        let data: Vec<f32> = samples
            .iter()
            .flat_map(|s| s.lidar.as_ref().expect("voxelised").0.iter().copied())
            .collect();
        Tensor::<1>::from_floats(data.as_slice(), device).reshape([
            b,
            POINT_FEATURES,
            dims[0],
            dims[1],
            dims[2],
        ])
    });
    let labels: Vec<i64> = samples
        .iter()
        .flat_map(|s| s.labels.iter().map(|&v| v as i64))
        .collect();
    let labels = Tensor::<1, Int>::from_ints(labels.as_slice(), device)
        .reshape([b, GRID_XY, GRID_XY, GRID_Z]);
    let mirrored = samples.iter().map(|s| s.mirrored).collect();
    (
        Inputs {
            images,
            lidar,
            mirrored,
        },
        labels,
    )
}
