//! burn's `Conv1d`, `Conv2d` and `ConvTranspose2d` modules (their parameters,
//! initialisation and records unchanged) evaluated as 3-D convolutions with
//! the long spatial axis on the depth axis: `forward_rows` is `forward`,
//! computed by a faster path on the flex backend.
//!
//! Why: burn computes a convolution's weight gradient as another convolution
//! in which the batch is the input-channel axis and the output gradient is
//! the kernel (burn-backend `conv2d_weight_grad_no_groups`). With batch 1 and
//! at most 16 output channels, flex 0.22 sends that convolution to its
//! direct "small channel" path, made for 3x3 filters over large images: here
//! its kernel is the whole feature map and its output a 3x3 patch, so the
//! loop runs over thousands of kernel taps a few multiply-adds at a time.
//! That path took 56 % of the tiny config's training step (perf, 2 cores).
//! The path applies only to 2-D convolutions with a depth of 1; with the rows
//! on the depth axis flex uses im2col + GEMM in the forward and both
//! backward passes. The sums are the same convolution.
//!
//! Only on flex: other backends (cubecl's wgpu and CUDA) run `forward`
//! unchanged, since their 2-D kernels have no such path and their 3-D ones
//! are not tuned as their 2-D ones are.

use burn::nn::conv::{Conv1d, Conv2d, ConvTranspose2d};
use burn::nn::{PaddingConfig1d, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::module::{conv3d, conv_transpose3d};
use burn::tensor::ops::{ConvOptions, ConvTransposeOptions, PadMode};

/// True when `x` lives on the flex (CPU) backend, with or without autodiff.
fn on_flex<const D: usize>(x: &Tensor<D>) -> bool {
    x.device().as_dispatch() == Device::flex().as_dispatch()
}

/// "Same" padding as burn-nn (and TensorFlow's SAME) define it, whose
/// function is private to burn-nn: the output has ceil(size / stride)
/// samples; the padding that needs, odd total split with the extra sample at
/// the end. Like burn, it does not account for dilation.
fn same_padding(kernel: usize, stride: usize, size_in: usize) -> (usize, usize) {
    let size_out = size_in.div_ceil(stride);
    let total = match size_out {
        0 => 0,
        n => ((n - 1) * stride + kernel).saturating_sub(size_in),
    };
    (total / 2, total - total / 2)
}

/// `conv3d` with a (begin, end) padding per axis. burn's `conv3d` takes
/// symmetric padding only: an asymmetric one is applied to the input as zeros.
fn conv3d_padded(
    input: Tensor<5>,
    weight: Tensor<5>,
    bias: Option<Tensor<1>>,
    stride: [usize; 3],
    padding: [(usize, usize); 3],
    dilation: [usize; 3],
    groups: usize,
) -> Tensor<5> {
    let (input, padding) = match padding.iter().all(|(begin, end)| begin == end) {
        true => (input, padding.map(|(begin, _)| begin)),
        false => {
            let [d, h, w] = padding;
            let zeros = PadMode::Constant(0.0);
            (input.pad([(0, 0), (0, 0), d, h, w], zeros), [0; 3])
        }
    };
    conv3d(
        input,
        weight,
        bias,
        ConvOptions::new(stride, padding, dilation, groups),
    )
}

/// A convolution module evaluated with its long axis on the depth axis.
pub trait ForwardRows<const D: usize> {
    /// The same output as the module's `forward`.
    fn forward_rows(&self, input: Tensor<D>) -> Tensor<D>;
}

impl ForwardRows<4> for Conv2d {
    /// `[b, c, h, w]` as `[b, c, h, 1, w]`, the kernel as `[o, i, kh, 1, kw]`.
    fn forward_rows(&self, input: Tensor<4>) -> Tensor<4> {
        if !on_flex(&input) {
            return self.forward(input);
        }
        let [b, c, h, w] = input.dims();
        let ((top, bottom), (left, right)) = match self.padding {
            PaddingConfig2d::Valid => ((0, 0), (0, 0)),
            PaddingConfig2d::Explicit(top, left, bottom, right) => ((top, bottom), (left, right)),
            PaddingConfig2d::Same => (
                same_padding(self.kernel_size[0], self.stride[0], h),
                same_padding(self.kernel_size[1], self.stride[1], w),
            ),
        };
        let [o, i, kh, kw] = self.weight.dims();
        let out = conv3d_padded(
            input.reshape([b, c, h, 1, w]),
            self.weight.val().reshape([o, i, kh, 1, kw]),
            self.bias.as_ref().map(|bias| bias.val()),
            [self.stride[0], 1, self.stride[1]],
            [(top, bottom), (0, 0), (left, right)],
            [self.dilation[0], 1, self.dilation[1]],
            self.groups,
        );
        let [_, _, ho, _, wo] = out.dims();
        out.reshape([b, o, ho, wo])
    }
}

impl ForwardRows<3> for Conv1d {
    /// `[b, c, l]` as `[b, c, l, 1, 1]`, the kernel as `[o, i, k, 1, 1]`.
    fn forward_rows(&self, input: Tensor<3>) -> Tensor<3> {
        if !on_flex(&input) {
            return self.forward(input);
        }
        let [b, c, l] = input.dims();
        let (begin, end) = match self.padding {
            PaddingConfig1d::Valid => (0, 0),
            PaddingConfig1d::Explicit(begin, end) => (begin, end),
            PaddingConfig1d::Same => same_padding(self.kernel_size, self.stride, l),
        };
        let [o, i, k] = self.weight.dims();
        let out = conv3d_padded(
            input.reshape([b, c, l, 1, 1]),
            self.weight.val().reshape([o, i, k, 1, 1]),
            self.bias.as_ref().map(|bias| bias.val()),
            [self.stride, 1, 1],
            [(begin, end), (0, 0), (0, 0)],
            [self.dilation, 1, 1],
            self.groups,
        );
        let lo = out.dims()[2];
        out.reshape([b, o, lo])
    }
}

impl ForwardRows<4> for ConvTranspose2d {
    /// `[b, c, h, w]` as `[b, c, h, 1, w]`, the kernel as `[i, o, kh, 1, kw]`.
    fn forward_rows(&self, input: Tensor<4>) -> Tensor<4> {
        if !on_flex(&input) {
            return self.forward(input);
        }
        let [b, c, h, w] = input.dims();
        let options = ConvTransposeOptions::new(
            [self.stride[0], 1, self.stride[1]],
            [self.padding[0], 0, self.padding[1]],
            [self.padding_out[0], 0, self.padding_out[1]],
            [self.dilation[0], 1, self.dilation[1]],
            self.groups,
        );
        let [i, o, kh, kw] = self.weight.dims();
        let out = conv_transpose3d(
            input.reshape([b, c, h, 1, w]),
            self.weight.val().reshape([i, o, kh, 1, kw]),
            self.bias.as_ref().map(|bias| bias.val()),
            options,
        );
        let [_, oc, ho, _, wo] = out.dims();
        out.reshape([b, oc, ho, wo])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::conv::{Conv1dConfig, Conv2dConfig, ConvTranspose2dConfig};
    use burn::tensor::{Distribution, Tolerance};

    fn random<const D: usize>(shape: [usize; D], d: &Device) -> Tensor<D> {
        Tensor::random(shape, Distribution::Uniform(-1.0, 1.0), d)
    }

    #[test]
    fn conv2d_rows_equals_forward_for_strides_padding_and_dilation() {
        let _draws = crate::test_rng::seeded(2);
        let d = Device::flex();
        for (k, stride, pad, dilation) in [(3, 1, 1, 1), (3, 2, 1, 1), (7, 2, 3, 1), (1, 2, 0, 1)]
            .into_iter()
            .chain([(3, 1, 2, 2)])
        {
            // asymmetric: top, left, bottom, right
            let conv = Conv2dConfig::new([3, 5], [k, k])
                .with_stride([stride, stride])
                .with_dilation([dilation, dilation])
                .with_padding(PaddingConfig2d::Explicit(pad, pad + 1, pad + 1, pad))
                .init(&d);
            let x = random([2, 3, 9, 14], &d);
            conv.forward_rows(x.clone())
                .into_data()
                .assert_approx_eq::<f32>(&conv.forward(x).into_data(), Tolerance::absolute(1e-5));
        }
    }

    #[test]
    fn conv2d_rows_equals_forward_with_same_and_valid_padding() {
        let _draws = crate::test_rng::seeded(3);
        let d = Device::flex();
        for (k, stride) in [(3, 1), (4, 1), (3, 2), (4, 3)] {
            for padding in [PaddingConfig2d::Same, PaddingConfig2d::Valid] {
                let conv = Conv2dConfig::new([2, 3], [k, k])
                    .with_stride([stride, stride])
                    .with_padding(padding)
                    .init(&d);
                let x = random([1, 2, 10, 13], &d);
                conv.forward_rows(x.clone())
                    .into_data()
                    .assert_approx_eq::<f32>(
                        &conv.forward(x).into_data(),
                        Tolerance::absolute(1e-5),
                    );
            }
        }
    }

    #[test]
    fn conv1d_rows_equals_forward() {
        let _draws = crate::test_rng::seeded(4);
        let d = Device::flex();
        for (k, stride, padding) in [
            (3, 1, PaddingConfig1d::Explicit(1, 2)),
            (3, 1, PaddingConfig1d::Same),
            (4, 2, PaddingConfig1d::Same),
            (3, 2, PaddingConfig1d::Valid),
        ] {
            let conv = Conv1dConfig::new(4, 6, k)
                .with_stride(stride)
                .with_padding(padding)
                .init(&d);
            let x = random([2, 4, 11], &d);
            conv.forward_rows(x.clone())
                .into_data()
                .assert_approx_eq::<f32>(&conv.forward(x).into_data(), Tolerance::absolute(1e-5));
        }
    }

    #[test]
    fn conv_transpose2d_rows_equals_forward() {
        let _draws = crate::test_rng::seeded(5);
        let d = Device::flex();
        let conv = ConvTranspose2dConfig::new([4, 3], [2, 2])
            .with_stride([2, 2])
            .init(&d);
        let x = random([1, 4, 5, 7], &d);
        let y = conv.forward_rows(x.clone());
        assert_eq!(y.dims(), [1, 3, 10, 14]);
        y.into_data()
            .assert_approx_eq::<f32>(&conv.forward(x).into_data(), Tolerance::absolute(1e-5));
    }

    #[test]
    fn the_rows_path_is_taken_on_flex_with_and_without_autodiff() {
        for d in [Device::flex(), Device::flex().autodiff()] {
            assert!(on_flex(&Tensor::<2>::zeros([1, 1], &d)));
        }
    }

    #[test]
    fn weight_gradients_equal_those_of_forward() {
        let _draws = crate::test_rng::seeded(6);
        let d = Device::flex().autodiff();
        let conv = Conv2dConfig::new([2, 4], [3, 3])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init(&d);
        let x = random([1, 2, 8, 12], &d);
        let grad_of = |y: Tensor<4>| {
            let grads = (y.clone() * y).sum().backward();
            conv.weight.val().grad(&grads).expect("weight grad")
        };
        let rows = grad_of(conv.forward_rows(x.clone()));
        let plain = grad_of(conv.forward(x));
        rows.into_data()
            .assert_approx_eq::<f32>(&plain.into_data(), Tolerance::absolute(1e-3));
    }
}
