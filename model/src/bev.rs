//! The BEV encoder (SECOND with its FPN neck, Yan et al. 2018) and the
//! occupancy head that reshapes BEV channels into 16 height bins x 13 classes.

use crate::conv_rows::ForwardRows;
use crate::grid::{GRID_Z, NUM_CLASSES};
use burn::nn::conv::{Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// BEV encoder configuration: two SECOND stages (stride 1 and 2).
#[derive(Config, Debug)]
pub struct BevEncoderConfig {
    pub in_channels: usize,
    /// Width of the first stage; the second doubles it.
    #[config(default = 64)]
    pub width: usize,
    /// 3x3 convs per stage after the first.
    #[config(default = 2)]
    pub layers: usize,
}

#[derive(Module, Debug)]
pub struct ConvBnRelu {
    conv: Conv2d,
    bn: BatchNorm,
}

impl ConvBnRelu {
    fn new(cin: usize, cout: usize, stride: usize, device: &Device) -> ConvBnRelu {
        ConvBnRelu {
            conv: Conv2dConfig::new([cin, cout], [3, 3])
                .with_stride([stride, stride])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .with_bias(false)
                .init(device),
            bn: BatchNormConfig::new(cout).init(device),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        relu(self.bn.forward(self.conv.forward_rows(x)))
    }
}

/// SECOND backbone plus FPN neck, and the occupancy head.
#[derive(Module, Debug)]
pub struct BevEncoder {
    stage1: Vec<ConvBnRelu>,
    stage2: Vec<ConvBnRelu>,
    up1: Conv2d,
    up2: ConvTranspose2d,
    head: Conv2d,
}

impl BevEncoderConfig {
    pub fn init(&self, device: &Device) -> BevEncoder {
        let (w1, w2) = (self.width, 2 * self.width);
        let stage = |cin: usize, cout: usize, stride: usize| {
            let mut s = vec![ConvBnRelu::new(cin, cout, stride, device)];
            for _ in 0..self.layers {
                s.push(ConvBnRelu::new(cout, cout, 1, device));
            }
            s
        };
        BevEncoder {
            stage1: stage(self.in_channels, w1, 1),
            stage2: stage(w1, w2, 2),
            up1: Conv2dConfig::new([w1, w1], [1, 1]).init(device),
            up2: ConvTranspose2dConfig::new([w2, w1], [2, 2])
                .with_stride([2, 2])
                .init(device),
            head: Conv2dConfig::new([2 * w1, GRID_Z * NUM_CLASSES], [1, 1]).init(device),
        }
    }
}

impl BevEncoder {
    /// BEV features (B, C, 64, 64) -> class logits (B, 13, 64, 64, 16)
    /// (X, Y, Z as the label arrays).
    pub fn forward(&self, bev: Tensor<4>) -> Tensor<5> {
        let mut a = bev;
        for l in &self.stage1 {
            a = l.forward(a);
        }
        let mut b = a.clone();
        for l in &self.stage2 {
            b = l.forward(b);
        }
        let neck = Tensor::cat(vec![self.up1.forward_rows(a), self.up2.forward_rows(b)], 1);
        let logits = self.head.forward_rows(neck);
        let [n, _, x, y] = logits.dims();
        // channels are (height bin, class): (B, Z, 13, X, Y) -> (B, 13, X, Y, Z)
        logits
            .reshape([n, GRID_Z, NUM_CLASSES, x, y])
            .permute([0, 2, 3, 4, 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logits_have_the_label_grid_shape() {
        let _draws = crate::test_rng::seeded(1);
        let d = Device::flex();
        let enc = BevEncoderConfig::new(8)
            .with_width(8)
            .with_layers(1)
            .init(&d);
        let out = enc.forward(Tensor::<4>::ones([2, 8, 64, 64], &d));
        assert_eq!(out.dims(), [2, 13, 64, 64, 16]);
    }
}
