//! The image encoder: a ResNet-18-style backbone (basic blocks) and an FPN
//! whose finest output is at 1/8 of the input resolution (RIG.md).
//! The paper's config is ResNet-18 (width 64, 2 blocks per stage); the tiny
//! config narrows and shortens it for CPU tests.

use crate::conv_rows::ForwardRows;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::interpolate::{Interpolate2d, Interpolate2dConfig, InterpolateMode};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// Encoder configuration.
#[derive(Config, Debug)]
pub struct EncoderConfig {
    /// Input channels (3 for RGB, 1 for thermal, 4 for the polarization angles).
    pub in_channels: usize,
    /// Width of the first stage (ResNet-18: 64); stages double it.
    #[config(default = 64)]
    pub width: usize,
    /// Basic blocks per stage (ResNet-18: 2).
    #[config(default = 2)]
    pub blocks: usize,
    /// FPN output channels.
    #[config(default = 128)]
    pub out_channels: usize,
}

/// conv3x3 - BN - ReLU - conv3x3 - BN, plus the (projected) input, ReLU.
#[derive(Module, Debug)]
pub struct BasicBlock {
    conv1: Conv2d,
    bn1: BatchNorm,
    conv2: Conv2d,
    bn2: BatchNorm,
    down: Option<(Conv2d, BatchNorm)>,
}

fn conv(cin: usize, cout: usize, k: usize, stride: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([cin, cout], [k, k])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(k / 2, k / 2, k / 2, k / 2))
        .with_bias(false)
        .init(device)
}

impl BasicBlock {
    fn new(cin: usize, cout: usize, stride: usize, device: &Device) -> BasicBlock {
        BasicBlock {
            conv1: conv(cin, cout, 3, stride, device),
            bn1: BatchNormConfig::new(cout).init(device),
            conv2: conv(cout, cout, 3, 1, device),
            bn2: BatchNormConfig::new(cout).init(device),
            down: (stride != 1 || cin != cout).then(|| {
                (
                    conv(cin, cout, 1, stride, device),
                    BatchNormConfig::new(cout).init(device),
                )
            }),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = relu(self.bn1.forward(self.conv1.forward_rows(x.clone())));
        let y = self.bn2.forward(self.conv2.forward_rows(y));
        let skip = match &self.down {
            Some((c, b)) => b.forward(c.forward_rows(x)),
            None => x,
        };
        relu(y + skip)
    }
}

/// The encoder: stem (1/4), four stages (1/4, 1/8, 1/16, 1/32), FPN to 1/8.
#[derive(Module, Debug)]
pub struct Encoder {
    stem: Conv2d,
    stem_bn: BatchNorm,
    pool: MaxPool2d,
    stages: Vec<Vec<BasicBlock>>,
    lateral: Vec<Conv2d>,
    smooth: Conv2d,
    up: Interpolate2d,
}

impl EncoderConfig {
    pub fn init(&self, device: &Device) -> Encoder {
        let w = self.width;
        let widths = [w, 2 * w, 4 * w, 8 * w];
        let mut stages = Vec::new();
        let mut cin = w;
        for (s, &cout) in widths.iter().enumerate() {
            let stride = if s == 0 { 1 } else { 2 };
            let mut blocks = vec![BasicBlock::new(cin, cout, stride, device)];
            for _ in 1..self.blocks.max(1) {
                blocks.push(BasicBlock::new(cout, cout, 1, device));
            }
            stages.push(blocks);
            cin = cout;
        }
        let lateral = widths[1..]
            .iter()
            .map(|&c| Conv2dConfig::new([c, self.out_channels], [1, 1]).init(device))
            .collect();
        Encoder {
            stem: conv(self.in_channels, w, 7, 2, device),
            stem_bn: BatchNormConfig::new(w).init(device),
            pool: MaxPool2dConfig::new([3, 3])
                .with_strides([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(),
            stages,
            lateral,
            smooth: Conv2dConfig::new([self.out_channels, self.out_channels], [3, 3])
                .with_padding(PaddingConfig2d::Same)
                .init(device),
            up: Interpolate2dConfig::new()
                .with_scale_factor(Some([2.0, 2.0]))
                .with_mode(InterpolateMode::Nearest)
                .init(),
        }
    }
}

impl Encoder {
    /// Features at 1/8 of the input (B, out_channels, H / 8, W / 8); H and W
    /// must be multiples of 32.
    pub fn forward(&self, image: Tensor<4>) -> Tensor<4> {
        let mut x = self
            .pool
            .forward(relu(self.stem_bn.forward(self.stem.forward_rows(image))));
        let mut levels = Vec::new();
        for stage in &self.stages {
            for block in stage {
                x = block.forward(x);
            }
            levels.push(x.clone());
        }
        // top-down: 1/32 -> 1/16 -> 1/8
        let mut top = self.lateral[2].forward_rows(levels[3].clone());
        top = self.up.forward(top) + self.lateral[1].forward_rows(levels[2].clone());
        top = self.up.forward(top) + self.lateral[0].forward_rows(levels[1].clone());
        self.smooth.forward_rows(top)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn features_come_out_at_one_eighth() {
        let _draws = crate::test_rng::seeded(7);
        let d = Device::flex();
        let enc = EncoderConfig::new(3)
            .with_width(8)
            .with_blocks(1)
            .with_out_channels(16)
            .init(&d);
        // a 1/8-scale ERP strip (512 x 64)
        let x = Tensor::<4>::ones([2, 3, 64, 512], &d);
        assert_eq!(enc.forward(x).dims(), [2, 16, 8, 64]);
    }
}
