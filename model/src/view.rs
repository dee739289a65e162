//! The view transform from an image's features to the BEV grid, LSS-style
//! (Philion and Fidler, ECCV 2020): each feature pixel predicts a distribution
//! over depth bins and a context vector; their outer product is placed along
//! the pixel's exact ray (the ERP strip's rays for the PAL, the pinhole rays for
//! thermal and polarization, all in the LiDAR frame) and sum-pooled into the
//! 64 x 64 BEV cells.
//!
//! The rays are data (`RayTable`, built by the caller from the calibration);
//! the cell of every (depth bin, pixel) is precomputed once (`SplatIndex`).

use crate::conv_rows::ForwardRows;
use crate::grid::{voxel_of, GRID_XY};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::prelude::*;
use burn::tensor::activation::softmax;
use burn::tensor::IndexingUpdateOp;

/// The rays of a feature map: per pixel (row-major, H x W) an origin (m) and
/// a unit direction, LiDAR frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RayTable {
    pub height: usize,
    pub width: usize,
    pub origins_m: Vec<[f32; 3]>,
    pub directions: Vec<[f32; 3]>,
}

/// Rays from the LiDAR origin fanning round it: one per pixel of an h x w
/// map, azimuth across the columns, elevation -17..+17 degrees down the rows
/// (a stand-in for tests and benchmarks; datasets give the exact ERP rays).
pub fn fan_rays(h: usize, w: usize) -> RayTable {
    let mut directions = Vec::with_capacity(h * w);
    for y in 0..h {
        for x in 0..w {
            let az = std::f32::consts::TAU * (x as f32 + 0.5) / w as f32;
            let el = 0.3 - 0.6 * (y as f32 + 0.5) / h as f32;
            directions.push([el.cos() * az.cos(), el.cos() * az.sin(), el.sin()]);
        }
    }
    RayTable {
        height: h,
        width: w,
        origins_m: vec![[0.0; 3]; h * w],
        directions,
    }
}

/// Depth bins: centres from `min_m` to `max_m`, `count` of them, evenly spaced.
pub fn depth_bins_m(min_m: f32, max_m: f32, count: usize) -> Vec<f32> {
    let step = (max_m - min_m) / count as f32;
    (0..count)
        .map(|k| min_m + (k as f32 + 0.5) * step)
        .collect()
}

/// For every (depth bin, pixel), the BEV cell (ix * 64 + iy) its point falls
/// in, or `GRID_XY^2` (a dump cell, dropped) outside the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct SplatIndex {
    pub bins: usize,
    pub cells: Vec<i64>,
}

impl SplatIndex {
    pub fn new(rays: &RayTable, depths_m: &[f32]) -> SplatIndex {
        let dump = (GRID_XY * GRID_XY) as i64;
        let mut cells = Vec::with_capacity(depths_m.len() * rays.origins_m.len());
        for &d in depths_m {
            for (o, r) in rays.origins_m.iter().zip(&rays.directions) {
                let p = [o[0] + d * r[0], o[1] + d * r[1], o[2] + d * r[2]];
                cells.push(match voxel_of(p) {
                    Some([i, j, _]) => (i * GRID_XY + j) as i64,
                    None => dump,
                });
            }
        }
        SplatIndex {
            bins: depths_m.len(),
            cells,
        }
    }
}

/// The depth and context head and the splat.
#[derive(Module, Debug)]
pub struct LiftSplat {
    head: Conv2d,
    bins: usize,
    channels: usize,
}

/// Configuration of the view transform.
#[derive(Config, Debug)]
pub struct LiftSplatConfig {
    pub in_channels: usize,
    /// BEV channels (the context vector's length).
    pub channels: usize,
    /// Depth bins.
    pub bins: usize,
}

impl LiftSplatConfig {
    pub fn init(&self, device: &Device) -> LiftSplat {
        LiftSplat {
            head: Conv2dConfig::new([self.in_channels, self.bins + self.channels], [1, 1])
                .init(device),
            bins: self.bins,
            channels: self.channels,
        }
    }
}

/// `x` (B, ...) with each sample b for which `mirrored[b]` is true flipped
/// along `dim` (samples past `mirrored`'s end are not).
pub fn flip_samples(x: Tensor<4>, mirrored: &[bool], dim: usize) -> Tensor<4> {
    let b = x.dims()[0];
    let flipped = |i: usize| mirrored.get(i).copied().unwrap_or(false);
    if !(0..b).any(flipped) {
        return x;
    }
    let parts: Vec<Tensor<4>> = (0..b)
        .map(|i| {
            let s = x.clone().narrow(0, i, 1);
            if flipped(i) {
                s.flip([dim])
            } else {
                s
            }
        })
        .collect();
    Tensor::cat(parts, 0)
}

impl LiftSplat {
    /// [`LiftSplat::forward`] of a batch in which the samples marked in
    /// `mirrored` show the scene mirrored about the LiDAR's x-z plane
    /// (y -> -y): their images flipped left-right, their points and labels
    /// mirrored. The image of a mirrored scene is the flipped image only for
    /// a camera on that plane looking along it; for the real rig (the PAL's
    /// 0.9 deg yaw, the thermal's principal point 5.6 px off centre, the
    /// cameras 35 mm off the plane) the flipped image's columns do not lie
    /// along the index's rays. So a mirrored sample's features are flipped
    /// back, splatted along the rays they were seen on, and the BEV is
    /// mirrored (cell y -> 63 - y, the grid being symmetric about y = 0):
    /// what the mirrored rig's own rays would give, whatever the rig. (The
    /// images are flipped about their centre: pixel u of the flipped image
    /// is what the mirrored rig's ray u sees.)
    pub fn forward_mirrored(
        &self,
        features: Tensor<4>,
        index: &SplatIndex,
        mirrored: &[bool],
    ) -> Tensor<4> {
        let seen = flip_samples(features, mirrored, 3);
        flip_samples(self.forward(seen, index), mirrored, 3)
    }

    /// Features (B, C, H, W) -> BEV (B, channels, 64, 64), with `index` built
    /// for this feature size and this module's depth bins.
    pub fn forward(&self, features: Tensor<4>, index: &SplatIndex) -> Tensor<4> {
        let [b, _, h, w] = features.dims();
        assert_eq!(index.bins, self.bins, "splat index for another bin count");
        assert_eq!(
            index.cells.len(),
            self.bins * h * w,
            "splat index for another size"
        );
        let device = features.device();
        let out = self.head.forward_rows(features);
        let depth = softmax(out.clone().narrow(1, 0, self.bins), 1); // (B, D, H, W)
        let context = out.narrow(1, self.bins, self.channels); // (B, C, H, W)
        let c = self.channels;
        // lifted (B, C, D, H, W) = context (B, C, 1, H, W) x depth (B, 1, D, H, W)
        let lifted = context
            .reshape([b, c, 1, h, w])
            .expand([b, c, self.bins, h, w])
            .mul(
                depth
                    .reshape([b, 1, self.bins, h, w])
                    .expand([b, c, self.bins, h, w]),
            );
        // points first: (D H W, B C), then summed into their cells
        let values = lifted.reshape([b * c, self.bins * h * w]).swap_dims(0, 1);
        let cells = GRID_XY * GRID_XY;
        let idx = Tensor::<1, Int>::from_ints(index.cells.as_slice(), &device);
        let bev = Tensor::<2>::zeros([cells + 1, b * c], &device).select_assign(
            0,
            idx,
            values,
            IndexingUpdateOp::Add,
        );
        bev.narrow(0, 0, cells)
            .swap_dims(0, 1)
            .reshape([b, c, GRID_XY, GRID_XY])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rays of a tiny 1 x 2 "image" from the origin: one along +x, one along +y.
    fn two_rays() -> RayTable {
        RayTable {
            height: 1,
            width: 2,
            origins_m: vec![[0.0; 3], [0.0; 3]],
            directions: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        }
    }

    #[test]
    fn splat_cells_follow_the_rays() {
        let depths = [1.0f32, 5.0, 20.0];
        let idx = SplatIndex::new(&two_rays(), &depths);
        // bin-major: (d = 1: +x, +y), (d = 5: ...), (d = 20: ...)
        let cell = |i: usize, j: usize| (i * GRID_XY + j) as i64;
        assert_eq!(idx.cells[0], cell(34, 32)); // (1, 0, 0): ix = floor(13.8 / 0.4) = 34
        assert_eq!(idx.cells[1], cell(32, 34));
        assert_eq!(idx.cells[2], cell(44, 32)); // x = 5: floor(17.8 / 0.4) = 44
        assert_eq!(idx.cells[4], (GRID_XY * GRID_XY) as i64); // x = 20: outside
        assert_eq!(depth_bins_m(1.0, 3.0, 2), vec![1.5, 2.5]);
    }

    #[test]
    fn the_splat_conserves_context_mass_inside_the_grid() {
        let _draws = crate::test_rng::seeded(11);
        let d = Device::flex();
        let vt = LiftSplatConfig::new(4, 3, 2).init(&d);
        // both bins inside the grid: the depth weights sum to one per pixel, so
        // the BEV total equals the context total
        let idx = SplatIndex::new(&two_rays(), &[1.0, 5.0]);
        let f = Tensor::<4>::random([2, 4, 1, 2], burn::tensor::Distribution::Default, &d);
        let bev = vt.forward(f.clone(), &idx);
        assert_eq!(bev.dims(), [2, 3, 64, 64]);
        let ctx = vt
            .head
            .forward(f)
            .narrow(1, 2, 3)
            .sum()
            .into_scalar::<f32>();
        let total = bev.clone().sum().into_scalar::<f32>();
        assert!(
            (ctx - total).abs() < 1e-3 * ctx.abs().max(1.0),
            "{ctx} vs {total}"
        );
        // and only the four cells on the rays are non-zero
        let nz = bev
            .sum_dims(&[0, 1])
            .abs()
            .greater_elem(1e-9)
            .int()
            .sum()
            .into_scalar::<i64>();
        assert_eq!(nz, 4, "{nz} cells");
    }

    /// A camera 0.5 m off the mirror plane (y = 0), yawed 10 deg, its eight
    /// columns 6 deg apart: no column's mirror is another column.
    fn off_plane_rays() -> RayTable {
        let w = 8;
        let directions = (0..w)
            .map(|u| {
                let az = (10.0f32 + (u as f32 - 3.5) * 6.0).to_radians();
                [az.cos(), az.sin(), 0.0]
            })
            .collect();
        RayTable {
            height: 1,
            width: w,
            origins_m: vec![[0.0, 0.5, 0.0]; w],
            directions,
        }
    }

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    fn max_diff(a: &[f32], b: &[f32]) -> f32 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn a_mirrored_sample_splats_into_the_mirrored_cells() {
        let _draws = crate::test_rng::seeded(12);
        let d = Device::flex();
        // one depth bin: each pixel's whole context lands in one cell
        let vt = LiftSplatConfig::new(4, 3, 1).init(&d);
        let idx = SplatIndex::new(&off_plane_rays(), &[6.0]);
        let f = Tensor::<4>::random([1, 4, 1, 8], burn::tensor::Distribution::Default, &d);
        let plain = values(vt.forward(f.clone(), &idx));
        // the mirrored rig: each camera ray y -> -y, its columns reversed
        // (column u of the flipped image is column w - 1 - u of the plain)
        let rays = off_plane_rays();
        let m = |v: [f32; 3]| [v[0], -v[1], v[2]];
        let w = rays.width;
        let mirrored_rays = RayTable {
            origins_m: (0..w).map(|u| m(rays.origins_m[w - 1 - u])).collect(),
            directions: (0..w).map(|u| m(rays.directions[w - 1 - u])).collect(),
            ..rays
        };
        let mirrored_rig = SplatIndex::new(&mirrored_rays, &[6.0]);
        assert_ne!(mirrored_rig, idx);
        let mirrored_bev = values(vt.forward(f.clone().flip([3]), &mirrored_rig));
        // a batch of the sample and its mirror (image flipped left-right)
        let batch = Tensor::cat(vec![f.clone(), f.clone().flip([3])], 0);
        let got = vt.forward_mirrored(batch, &idx, &[false, true]);
        let (got0, got1) = (
            values(got.clone().narrow(0, 0, 1)),
            values(got.narrow(0, 1, 1)),
        );
        assert!(max_diff(&got0, &plain) < 1e-6, "the plain sample moved");
        assert!(
            max_diff(&got1, &mirrored_bev) < 1e-6,
            "the mirrored sample is not what the mirrored rig's rays give"
        );
        assert!(got1.iter().any(|&v| v.abs() > 1e-3), "an empty BEV");
        // splatting the flipped image along the rays as they are puts its
        // columns in other cells: what the mirror did before
        let naive = values(vt.forward(f.flip([3]), &idx));
        assert!(max_diff(&naive, &mirrored_bev) > 1e-2);
    }
}
