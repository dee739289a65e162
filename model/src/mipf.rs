//! MIPF, multimodal information prompt fusion (PanoMMOcc, RIG.md "VoxelHound"):
//! the LiDAR BEV cells query a handful of prompts, one per image modality.
//!
//! F_l~ = phi_l(F_l), F_m~ = phi_m(F_m) (1x1 convs); P_m = MLP_m(GAP(F_m~));
//! P = stack of the prompts (M x d_p); F_attn = softmax(F_l~ (W_K P)^T /
//! sqrt(D / h)) W_V P with the BEV cells as queries and h heads of D / h
//! channels; M = sigmoid(gamma(F_attn)), gamma a 1x1 conv; F_f = F_l~ + M * F_l~.
//! Paper's best: prompt dimension 8, 8 heads.
//!
//! F_l here is the cells' LiDAR BEV features with the image modalities' BEV
//! features concatenated (the concat fusion's input), not the LiDAR's alone.
//! Read literally, the formula gives the images no spatial path: they enter
//! only through global prompts, and with one image modality (C+L) the
//! softmax runs over one key, so the attention is the same vector for every
//! cell and the camera can only scale the LiDAR features by one factor in
//! (1, 2). An audit measured it: a C+L model's predictions changed in 1 of
//! 1.57 M voxels when every panorama was blanked, and W_K received no
//! gradient at all. The paper's MIPF fuses the panoramic cues with the
//! auxiliary modalities; with the images in F_l, MIPF is the concat fusion
//! plus the prompts' gating, and the MIPF-vs-concat ablation measures the
//! prompts.

use crate::conv_rows::ForwardRows;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid, softmax};

/// MIPF's configuration.
#[derive(Config, Debug)]
pub struct MipfConfig {
    /// Channels of the LiDAR BEV features.
    pub lidar_channels: usize,
    /// Channels of each image modality's BEV features (on the LiDAR's BEV grid).
    pub image_channels: Vec<usize>,
    /// Fused width D.
    pub channels: usize,
    /// Prompt dimension d_p (paper: 8).
    #[config(default = 8)]
    pub prompt_dim: usize,
    /// Attention heads h (paper: 8); must divide `channels`.
    #[config(default = 8)]
    pub heads: usize,
}

/// One image modality's prompt branch: phi_m then MLP_m.
#[derive(Module, Debug)]
pub struct PromptBranch {
    phi: Conv2d,
    mlp1: Linear,
    mlp2: Linear,
}

/// The MIPF module.
#[derive(Module, Debug)]
pub struct Mipf {
    phi_l: Conv2d,
    branches: Vec<PromptBranch>,
    w_k: Linear,
    w_v: Linear,
    gamma: Conv2d,
    heads: usize,
}

impl MipfConfig {
    pub fn init(&self, device: &Device) -> Mipf {
        assert!(
            self.heads > 0 && self.channels.is_multiple_of(self.heads),
            "MIPF: {} heads do not divide {} channels",
            self.heads,
            self.channels
        );
        let one_by_one = |cin, cout| Conv2dConfig::new([cin, cout], [1, 1]).init(device);
        let d = self.channels;
        Mipf {
            phi_l: one_by_one(
                self.lidar_channels + self.image_channels.iter().sum::<usize>(),
                d,
            ),
            branches: self
                .image_channels
                .iter()
                .map(|&c| PromptBranch {
                    phi: one_by_one(c, d),
                    mlp1: LinearConfig::new(d, d).init(device),
                    mlp2: LinearConfig::new(d, self.prompt_dim).init(device),
                })
                .collect(),
            w_k: LinearConfig::new(self.prompt_dim, d).init(device),
            w_v: LinearConfig::new(self.prompt_dim, d).init(device),
            gamma: one_by_one(d, d),
            heads: self.heads,
        }
    }
}

impl Mipf {
    /// Fuses the LiDAR BEV (B, C_l, X, Y) with the image modalities' BEV maps
    /// (B, C_m, X, Y), in the configured order: (B, D, X, Y).
    pub fn forward(&self, lidar: Tensor<4>, images: Vec<Tensor<4>>) -> Tensor<4> {
        assert_eq!(
            images.len(),
            self.branches.len(),
            "one map per image modality"
        );
        let cells = Tensor::cat([vec![lidar], images.clone()].concat(), 1);
        let f_l = self.phi_l.forward_rows(cells);
        let [b, d, x, y] = f_l.dims();
        let prompts: Vec<Tensor<2>> = self
            .branches
            .iter()
            .zip(images)
            .map(|(br, f_m)| {
                let g = br.phi.forward_rows(f_m).mean_dims(&[2, 3]).reshape([b, d]);
                br.mlp2.forward(relu(br.mlp1.forward(g)))
            })
            .collect();
        let p = Tensor::stack::<3>(prompts, 1); // (B, M, d_p)
        let queries = f_l.clone().reshape([b, d, x * y]).swap_dims(1, 2); // (B, N, D)
        let attn = prompt_attention(
            queries,
            self.w_k.forward(p.clone()),
            self.w_v.forward(p),
            self.heads,
        );
        let f_attn = attn.swap_dims(1, 2).reshape([b, d, x, y]);
        let gate = sigmoid(self.gamma.forward_rows(f_attn));
        f_l.clone() + gate * f_l
    }
}

/// Multi-head attention of `queries` (B, N, D) over `keys` and `values`
/// (B, M, D), each head on D / h channels scaled by 1 / sqrt(D / h); no query
/// projection (the cells' features are the queries). Returns (B, N, D).
pub fn prompt_attention(
    queries: Tensor<3>,
    keys: Tensor<3>,
    values: Tensor<3>,
    heads: usize,
) -> Tensor<3> {
    let [b, n, d] = queries.dims();
    let [_, m, _] = keys.dims();
    let dh = d / heads;
    let split = |t: Tensor<3>, len: usize| t.reshape([b, len, heads, dh]).swap_dims(1, 2); // (B, h, len, dh)
    let (q, k, v) = (split(queries, n), split(keys, m), split(values, m));
    let scores = q.matmul(k.swap_dims(2, 3)).div_scalar((dh as f64).sqrt()); // (B, h, N, M)
    let out = softmax(scores, 3).matmul(v); // (B, h, N, dh)
    out.swap_dims(1, 2).reshape([b, n, d])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device() -> Device {
        Device::flex()
    }

    fn t3(v: &[f32], shape: [usize; 3]) -> Tensor<3> {
        Tensor::<1>::from_floats(v, &device()).reshape(shape)
    }

    #[test]
    fn attention_matches_a_hand_computation() {
        // one head, D = 2, one query q = (1, 0) over two prompts with keys
        // k1 = (2, 0), k2 = (0, 0): scores 2 / sqrt(2) and 0, weights
        // w1 = e^1.4142 / (e^1.4142 + 1) = 0.80443, w2 = 0.19557;
        // values v1 = (1, 2), v2 = (3, -1): out = (1.39114, 1.41328)
        let out = prompt_attention(
            t3(&[1.0, 0.0], [1, 1, 2]),
            t3(&[2.0, 0.0, 0.0, 0.0], [1, 2, 2]),
            t3(&[1.0, 2.0, 3.0, -1.0], [1, 2, 2]),
            1,
        );
        let v = out.into_data().try_to_vec::<f32>().unwrap();
        let w1 = 2f32.sqrt().exp() / (2f32.sqrt().exp() + 1.0);
        let want = [w1 + 3.0 * (1.0 - w1), 2.0 * w1 - (1.0 - w1)];
        assert!(
            (v[0] - want[0]).abs() < 1e-5 && (v[1] - want[1]).abs() < 1e-5,
            "{v:?} vs {want:?}"
        );
        assert!((want[0] - 1.39114).abs() < 1e-4);
    }

    #[test]
    fn heads_attend_on_their_own_channels() {
        // two heads of one channel each: head 1 sees only channel 0, head 2 channel 1
        let q = t3(&[1.0, -1.0], [1, 1, 2]);
        let k = t3(&[1.0, 0.0, 0.0, 1.0], [1, 2, 2]);
        let v = t3(&[10.0, 20.0, 30.0, 40.0], [1, 2, 2]);
        let out = prompt_attention(q, k, v, 2)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        // head 1: scores (1, 0) -> weights (e/(e+1), 1/(e+1)) on (10, 30)
        let a = 1f32.exp() / (1f32.exp() + 1.0);
        assert!((out[0] - (10.0 * a + 30.0 * (1.0 - a))).abs() < 1e-4);
        // head 2: scores (0, -1) -> weights (e/(e+1), 1/(e+1)) on (20, 40)
        assert!((out[1] - (20.0 * a + 40.0 * (1.0 - a))).abs() < 1e-4);
    }

    #[test]
    fn fusion_keeps_the_lidar_map_shape_and_gates_within_0_to_2() {
        let _draws = crate::test_rng::seeded(9);
        let d = device();
        let mipf = MipfConfig::new(6, vec![4, 5], 16).init(&d);
        let lidar = Tensor::<4>::random([2, 6, 8, 8], burn::tensor::Distribution::Default, &d);
        let images = vec![
            Tensor::<4>::ones([2, 4, 8, 8], &d),
            Tensor::<4>::ones([2, 5, 8, 8], &d),
        ];
        let cells = Tensor::cat([vec![lidar.clone()], images.clone()].concat(), 1);
        let out = mipf.forward(lidar, images);
        assert_eq!(out.dims(), [2, 16, 8, 8]);
        // F_f = (1 + M) F_l~ with M in (0, 1): the ratio to phi_l(F_l) lies in (1, 2)
        let base = mipf.phi_l.forward(cells);
        let ratio = out
            .div(base.clone())
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let base = base.into_data().try_to_vec::<f32>().unwrap();
        for (r, b) in ratio.iter().zip(base) {
            if b.abs() > 1e-3 {
                assert!(*r > 1.0 - 1e-4 && *r < 2.0 + 1e-4, "{r}");
            }
        }
    }

    #[test]
    fn one_image_modality_reaches_the_cells_it_covers() {
        let _draws = crate::test_rng::seeded(10);
        // C+L: one prompt, so the attention is one vector for every cell; the
        // camera's BEV still changes the fused features where it changes
        let d = device();
        let mipf = MipfConfig::new(6, vec![4], 16).init(&d);
        let lidar = Tensor::<4>::random([1, 6, 8, 8], burn::tensor::Distribution::Default, &d);
        let blank = Tensor::<4>::zeros([1, 4, 8, 8], &d);
        let mut seen = vec![0f32; 4 * 64];
        // the camera sees something in cell (2, 5) only
        for c in 0..4 {
            seen[c * 64 + 2 * 8 + 5] = 1.0;
        }
        let seen = Tensor::<1>::from_floats(seen.as_slice(), &d).reshape([1, 4, 8, 8]);
        let a = mipf.forward(lidar.clone(), vec![blank]);
        let b = mipf.forward(lidar, vec![seen]);
        let diff: Vec<f32> = (b - a).abs().sum_dim(1).into_data().try_to_vec().unwrap();
        let at = diff[2 * 8 + 5];
        let elsewhere = diff
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 2 * 8 + 5)
            .fold(0f32, |m, (_, v)| m.max(*v));
        assert!(at > 0.05 && at > 5.0 * elsewhere, "{at} vs {elsewhere}");
    }
}
