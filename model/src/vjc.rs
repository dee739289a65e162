//! VJC, vertical jitter compensation (PanoMMOcc, RIG.md "VoxelHound"): between
//! the image encoder and the view transform, each sample's feature map is
//! resampled with a predicted vertical offset.
//!
//! F_v(c, h) = mean over w of F(c, h, w); dh = (2 / H) R(E_v(F_v)), with E_v a
//! small 1-D conv encoder over the rows (hidden width 64, the paper's best) and
//! R an adaptive average pool plus a linear layer giving the offset in rows;
//! F_comp = GridSample(F, G_0 + (0, dh)), bilinear, on the identity grid G_0 of
//! pixel centres (align_corners = false, so 2 / H is exactly one row).
//! The regression layer starts at zero, so an untrained VJC is the identity.
//!
//! The offset is bounded: rows = B tanh(r / B) for the regression's r, with
//! B = H / 4 (the identity for small offsets). Unbounded, one early training
//! run (tiny C+L model, lr 1e-2) drove it to 34 rows of an 8-row map, where
//! every sample reads the zero padding and the shift's gradient is zero: the
//! camera was switched off for good. A quarter of the map (16 of its 64
//! rows at full resolution, 128 strip rows: 11 deg of the ERP strip) is far
//! beyond a gait's tilt.

use crate::conv_rows::ForwardRows;
use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::pool::{AdaptiveAvgPool1d, AdaptiveAvgPool1dConfig};
use burn::nn::{Initializer, Linear, LinearConfig, PaddingConfig1d};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::ops::GridSampleOptions;

/// VJC's configuration.
#[derive(Config, Debug)]
pub struct VjcConfig {
    /// Channels of the image features it compensates.
    pub channels: usize,
    /// Hidden width of the row encoder E_v (paper: 64).
    #[config(default = 64)]
    pub hidden: usize,
}

/// The VJC module.
#[derive(Module, Debug)]
pub struct Vjc {
    conv1: Conv1d,
    conv2: Conv1d,
    pool: AdaptiveAvgPool1d,
    regress: Linear,
}

impl VjcConfig {
    pub fn init(&self, device: &Device) -> Vjc {
        let conv = |cin, cout| {
            Conv1dConfig::new(cin, cout, 3)
                .with_padding(PaddingConfig1d::Same)
                .init(device)
        };
        Vjc {
            conv1: conv(self.channels, self.hidden),
            conv2: conv(self.hidden, self.hidden),
            pool: AdaptiveAvgPool1dConfig::new(1).init(),
            regress: LinearConfig::new(self.hidden, 1)
                .with_initializer(Initializer::Zeros)
                .init(device),
        }
    }
}

impl Vjc {
    /// The predicted vertical offset of each sample, in rows of `f` (B),
    /// within +-H / 4.
    pub fn offset_rows(&self, f: Tensor<4>) -> Tensor<1> {
        let [b, c, h, _] = f.dims();
        let f_v = f.mean_dim(3).reshape([b, c, h]);
        let e = relu(self.conv2.forward_rows(relu(self.conv1.forward_rows(f_v))));
        let pooled = self.pool.forward(e);
        let [_, hidden, _] = pooled.dims();
        let r = self
            .regress
            .forward(pooled.reshape([b, hidden]))
            .reshape([b]);
        let bound = max_offset_rows(h);
        r.div_scalar(bound).tanh().mul_scalar(bound)
    }

    /// The compensated features and the offsets (rows) it applied.
    pub fn forward(&self, f: Tensor<4>) -> (Tensor<4>, Tensor<1>) {
        let rows = self.offset_rows(f.clone());
        (shift_rows(f, rows.clone()), rows)
    }
}

/// The bound of VJC's offset on a map of `h` rows: a quarter of it.
pub fn max_offset_rows(h: usize) -> f64 {
    h as f64 / 4.0
}

/// `f` sampled `rows` (per sample) further down: out(y) = f(y + rows), bilinear
/// between rows, zero beyond the map.
pub fn shift_rows(f: Tensor<4>, rows: Tensor<1>) -> Tensor<4> {
    let [b, _, h, w] = f.dims();
    let device = f.device();
    // pixel centres in normalised coordinates: (2 i + 1) / n - 1
    let centres = |n: usize| {
        Tensor::<1, Int>::arange(0..n as i64, &device)
            .float()
            .mul_scalar(2.0)
            .add_scalar(1.0)
            .div_scalar(n as f64)
            .sub_scalar(1.0)
    };
    let gx = centres(w).reshape([1, 1, w]).expand([b, h, w]);
    let dh = rows
        .mul_scalar(2.0 / h as f64)
        .reshape([b, 1, 1])
        .expand([b, h, w]);
    let gy = centres(h).reshape([1, h, 1]).expand([b, h, w]) + dh;
    let grid = Tensor::stack::<4>(vec![gx, gy], 3);
    f.grid_sample_2d(grid, GridSampleOptions::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device() -> Device {
        Device::flex()
    }

    /// A (1, 2, H, W) map whose value is the row index (+ 100 in channel 1).
    fn rows_map(h: usize, w: usize) -> Tensor<4> {
        let mut v = Vec::new();
        for c in 0..2 {
            for y in 0..h {
                for _ in 0..w {
                    v.push(y as f32 + 100.0 * c as f32);
                }
            }
        }
        Tensor::<1>::from_floats(v.as_slice(), &device()).reshape([1, 2, h, w])
    }

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn an_untrained_vjc_is_the_identity() {
        let _draws = crate::test_rng::seeded(12);
        let vjc = VjcConfig::new(2).init(&device());
        let f = rows_map(8, 5);
        let (out, rows) = vjc.forward(f.clone());
        assert_eq!(rows.into_data().try_to_vec::<f32>().unwrap(), vec![0.0]);
        for (a, b) in values(out).iter().zip(values(f)) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn an_offset_shifts_the_map_by_exactly_that_many_rows() {
        let (h, w) = (8, 3);
        let d = device();
        for (shift, check) in [(2.0f32, 2.0f32), (0.5, 0.5), (-1.0, -1.0)] {
            let out = values(shift_rows(rows_map(h, w), Tensor::from_floats([shift], &d)));
            for y in 0..h {
                let src = y as f32 + check;
                // inside the map the value is the source row; bilinear between rows
                if src >= 0.0 && src <= (h - 1) as f32 {
                    for x in 0..w {
                        let got = out[y * w + x];
                        assert!(
                            (got - src).abs() < 1e-4,
                            "shift {shift} row {y}: {got} vs {src}"
                        );
                        let got1 = out[h * w + y * w + x];
                        assert!((got1 - (src + 100.0)).abs() < 1e-3);
                    }
                }
            }
            // a whole row beyond the map reads zeros
            if shift >= 1.0 {
                assert_eq!(out[(h - 1) * w], 0.0);
            }
        }
    }

    #[test]
    fn the_offset_is_bounded_by_a_quarter_of_the_map() {
        let _draws = crate::test_rng::seeded(13);
        let d = device();
        // the regression's output r is its bias here (zero weights): rows =
        // (H / 4) tanh(r / (H / 4)), H / 4 = 2 rows on an 8-row map
        for (r, want) in [(1000.0f32, 2.0f32), (-1000.0, -2.0), (0.1, 0.099_917)] {
            let mut vjc = VjcConfig::new(2).init(&d);
            vjc.regress.bias = Some(burn::module::Param::from_tensor(Tensor::from_floats(
                [r],
                &d,
            )));
            let rows = values_1(vjc.offset_rows(rows_map(8, 5)));
            assert!((rows[0] - want).abs() < 1e-4, "{r}: {rows:?}");
        }
    }

    fn values_1(t: Tensor<1>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn offsets_have_one_value_per_sample() {
        let _draws = crate::test_rng::seeded(14);
        let vjc = VjcConfig::new(4).with_hidden(16).init(&device());
        let f = Tensor::<4>::ones([3, 4, 6, 10], &device());
        assert_eq!(vjc.offset_rows(f).dims(), [3]);
    }
}
