//! The networks' convolutions: 3x3 ones with many input channels as nine matrix products for
//! inference, 1x1 ones as one matrix product, and the routing of training's convolutions.
//!
//! burn-flex convolves by im2col over tiles of 512 output pixels, so a 15x20 feature map of
//! DenseFusion's encoder runs as one tile on one thread, and the im2col copy is nine times the
//! input. Here each kernel tap `(i, j)` is one matrix product of its `[C_out, C_in]` weights with
//! a strided view of the zero-padded input, and the nine products are summed:
//!
//! `out[o, y, x] = sum_(i, j) W_ij[o, :] . x_pad[:, y + i d, x + j d]`.
//!
//! The input is padded to width `W + 2d` and flattened, so tap `(i, j)` reads the contiguous
//! range starting at `i d (W + 2d) + j d` of every channel row. The product is then computed
//! for the `2d` padding columns too, and those are cut off at the end. No copy is made besides
//! the padding. The products go to the backend's matrix multiply, which is multithreaded for
//! every map size; measured against burn-flex's convolution on the encoder's shapes that take
//! this path, it is 1.1-2x faster (docs/infer.md).
//!
//! The taps' weights are contiguous `[C_out, C_in]` blocks once [`tap_major`] has stored the
//! weight tensor tap-major (a permuted view, so its shape and values are unchanged). Without
//! that, each forward permutes the weights once.
//!
//! Under autodiff on flex, `kernels::conv_grad` takes the same-size 3x3 convolutions, with its own
//! backward (im2col products on small maps, tap products on larger ones); other backends keep
//! burn's convolution and its backward. Both compute the same sums in a different order
//! (agreement to about 1e-6, tested). 1x1 convolutions at stride 1, without padding and in one
//! group, are one matrix product per sample on every backend ([`matmul_1x1`]).

use crate::kernels::taps::{tap_products, taps_efficient};
use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::prelude::*;

/// Whether `conv` on `x` goes through the tap products: see [`tap_shaped`]; not under autodiff.
pub fn uses_taps(conv: &Conv2d, x: &Tensor<4>) -> bool {
    tap_shaped(conv) && !x.device().is_autodiff()
}

/// A 3x3 kernel at stride 1, one group, padding equal to the dilation (same-size output).
pub fn same_size_3x3(conv: &Conv2d) -> bool {
    let [_, _, kh, kw] = conv.weight.dims();
    let [d, dw] = conv.dilation;
    let same_padding = matches!(
        conv.padding,
        PaddingConfig2d::Explicit(top, left, bottom, right)
            if top == d && left == d && bottom == d && right == d
    );
    [kh, kw] == [3, 3] && conv.stride == [1, 1] && conv.groups == 1 && d == dw && same_padding
}

/// [`same_size_3x3`] with [`taps_efficient`] channels.
pub fn tap_shaped(conv: &Conv2d) -> bool {
    let [c_out, c_in, _, _] = conv.weight.dims();
    same_size_3x3(conv) && taps_efficient(c_in, c_out)
}

/// `conv.forward(x)`. 1x1 kernels at stride 1 as matrix products ([`matmul_1x1`]). Without
/// autodiff, the 3x3 ones through the tap products where [`uses_taps`] says so. Under autodiff
/// on flex, the [`same_size_3x3`] convolutions go through [`super::conv_grad`]: the undilated
/// ones on every map, the dilated ones on maps small enough for its im2col kernels
/// ([`crate::kernels::conv_grad::im2col_sized`]). Larger dilated maps stay with burn: there the `2d`
/// padding columns that the tap products also compute cost more than they save.
pub fn conv2d(conv: &Conv2d, x: Tensor<4>) -> Tensor<4> {
    if pointwise_1x1(conv) {
        return with_bias(matmul_1x1(x, conv.weight.val()), conv);
    }
    #[cfg(all(feature = "autodiff", feature = "flex"))]
    if same_size_3x3(conv) && crate::kernels::conv_grad::on_autodiff_flex(&x) {
        let [_, _, h, w] = x.dims();
        if conv.dilation[0] == 1 || crate::kernels::conv_grad::im2col_sized(h, w) {
            let out = crate::kernels::conv_grad::tap_conv(x, conv.weight.val(), conv.dilation[0]);
            return with_bias(out, conv);
        }
    }
    if !uses_taps(conv, &x) {
        return conv.forward(x);
    }
    let out = tap_products(x, conv.weight.val(), conv.dilation[0]);
    with_bias(out, conv)
}

/// A 1x1 kernel at stride 1, one group, no padding: a matrix product over channels.
pub fn pointwise_1x1(conv: &Conv2d) -> bool {
    let [_, _, kh, kw] = conv.weight.dims();
    [kh, kw] == [1, 1]
        && conv.stride == [1, 1]
        && conv.groups == 1
        && matches!(
            conv.padding,
            PaddingConfig2d::Valid | PaddingConfig2d::Same | PaddingConfig2d::Explicit(0, 0, 0, 0)
        )
}

/// The 1x1 convolution of `x` `[B, C_in, H, W]` with `weight` `[C_out, C_in, 1, 1]`, no bias,
/// as one matrix product `[C_out, C_in] x [C_in, H W]` per sample. burn's convolution backward
/// computes a 1x1 kernel's weight gradient as a convolution with the output gradient as an
/// `H x W` kernel, one matrix-vector product per input channel, which dominates the pyramid
/// pooling's 2560->1024 bottleneck forward and backward (docs/train.md).
/// A matmul's backward is two matrix products.
pub(crate) fn matmul_1x1(x: Tensor<4>, weight: Tensor<4>) -> Tensor<4> {
    let [b, c_in, h, w] = x.dims();
    let c_out = weight.dims()[0];
    let mut weight = weight.reshape([1, c_out, c_in]);
    if b > 1 {
        weight = weight.expand([b, c_out, c_in]);
    }
    weight
        .matmul(x.reshape([b, c_in, h * w]))
        .reshape([b, c_out, h, w])
}

fn with_bias(out: Tensor<4>, conv: &Conv2d) -> Tensor<4> {
    match &conv.bias {
        Some(bias) => out + bias.val().reshape([1, -1, 1, 1]),
        None => out,
    }
}

/// `conv` with its weight stored tap-major (`[3, 3, C_out, C_in]` in memory, still
/// `[C_out, C_in, 3, 3]` in shape and value), so that [`conv2d`] reads each tap's weights as
/// one contiguous block. Convolutions that [`conv2d`] leaves to burn are returned unchanged
/// (burn would copy a permuted weight back on every call). Meant for fixed weights: a training
/// step replaces the tensor and undoes it.
pub fn tap_major(mut conv: Conv2d) -> Conv2d {
    if !tap_shaped(&conv) {
        return conv;
    }
    conv.weight = conv.weight.map(|w| {
        let device = w.device();
        let stored = Tensor::<4>::from_data(w.permute([2, 3, 0, 1]).into_data(), &device);
        stored.permute([2, 3, 0, 1])
    });
    conv
}

/// For tests of the convolution paths: the output of `forward(x)` and the gradients of
/// `sum(forward(x) * r)` with respect to `x`, `conv`'s weight and its bias (if any).
#[cfg(test)]
pub(crate) fn gradients(
    conv: &Conv2d,
    x: &Tensor<4>,
    r: &Tensor<4>,
    forward: impl Fn(Tensor<4>) -> Tensor<4>,
) -> (Tensor<4>, Tensor<4>, Tensor<4>, Option<Tensor<1>>) {
    let x = x.clone().detach().require_grad();
    let out = forward(x.clone());
    let grads = (out.clone() * r.clone()).sum().backward();
    let gx = x.grad(&grads).expect("input grad");
    let gw = conv.weight.grad(&grads).expect("weight grad");
    let gb = conv
        .bias
        .as_ref()
        .map(|p| p.grad(&grads).expect("bias grad"));
    (out.inner(), gx, gw, gb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::Distribution;

    fn conv(c_in: usize, c_out: usize, dilation: usize, bias: bool) -> Conv2d {
        Conv2dConfig::new([c_in, c_out], [3, 3])
            .with_dilation([dilation, dilation])
            .with_padding(PaddingConfig2d::Explicit(
                dilation, dilation, dilation, dilation,
            ))
            .with_bias(bias)
            .init(&Device::default())
    }

    /// The tap products against burn's convolution: dilations 1, 2 and 4, with and without
    /// bias, a batch of two, maps narrower than the dilated kernel, weights as loaded and
    /// stored tap-major.
    #[test]
    fn taps_match_burn_convolution() {
        let device = Device::default();
        let _rng = crate::device_rng::seeded(&device, 3);
        for (c_in, c_out, dilation, bias, [h, w]) in [
            (256, 8, 1, false, [5, 7]),
            (256, 16, 2, true, [6, 5]),
            (64, 16, 4, false, [3, 9]),
            (32, 16, 1, true, [8, 8]),
        ] {
            let conv = conv(c_in, c_out, dilation, bias);
            assert!(tap_shaped(&conv));
            let x = Tensor::<4>::random([2, c_in, h, w], Distribution::Normal(0.0, 1.0), &device);
            let expected = conv.forward(x.clone());
            let loaded = conv2d(&conv, x.clone());
            let stored = tap_major(conv.clone());
            let tapped = conv2d(&stored, x);
            assert_eq!(loaded.dims(), expected.dims());
            for (name, got) in [("as loaded", loaded), ("tap-major", tapped)] {
                let err: f32 = (got - expected.clone()).abs().max().into_scalar();
                assert!(
                    err < 1e-4,
                    "{c_in}->{c_out} d{dilation} {name}: max error {err}"
                );
            }
            // Same parameters: the stored weight reads back in PyTorch's order.
            let a: Vec<f32> = conv.weight.val().into_data().try_to_vec::<f32>().unwrap();
            let b: Vec<f32> = stored.weight.val().into_data().try_to_vec::<f32>().unwrap();
            assert_eq!(a, b);
        }
    }

    /// 1x1 convolutions as matrix products against burn's convolution: forward, and the
    /// gradients of the input, the weight and the bias, with a batch of two.
    #[test]
    fn pointwise_matches_burn_convolution() {
        let device = Device::default().autodiff();
        let _rng = crate::device_rng::seeded(&device, 5);
        let conv: Conv2d = Conv2dConfig::new([12, 7], [1, 1]).init(&device);
        assert!(pointwise_1x1(&conv));
        let x = Tensor::<4>::random([2, 12, 5, 6], Distribution::Normal(0.0, 1.0), &device);
        let r = Tensor::<4>::random([2, 7, 5, 6], Distribution::Normal(0.0, 1.0), &device);
        let run = |matmul: bool| {
            let (y, gx, gw, gb) = gradients(&conv, &x, &r, |x| {
                if matmul {
                    conv2d(&conv, x)
                } else {
                    conv.forward(x)
                }
            });
            (y, gx, gw, gb.expect("bias grad").reshape([1, 7, 1, 1]))
        };
        let (a, b) = (run(true), run(false));
        let pairs = [("output", a.0, b.0), ("input gradient", a.1, b.1)];
        for (name, got, want) in pairs {
            let err: f32 = (got - want).abs().max().into_scalar();
            assert!(err < 1e-5, "{name}: max error {err}");
        }
        let pairs = [("weight gradient", a.2, b.2), ("bias gradient", a.3, b.3)];
        for (name, got, want) in pairs {
            let err: f32 = (got - want.clone()).abs().max().into_scalar();
            let scale: f32 = want.abs().max().into_scalar();
            assert!(err < 1e-5 * (1.0 + scale), "{name}: max error {err}");
        }
    }

    #[test]
    fn other_shapes_stay_with_burn() {
        let _rng = crate::device_rng::lock();
        let few_inputs = conv(64, 64, 1, false);
        assert!(!tap_shaped(&few_inputs));
        let strided = Conv2dConfig::new([256, 8], [3, 3])
            .with_stride([2, 2])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init(&Device::default());
        assert!(!tap_shaped(&strided));
        let wide = Conv2dConfig::new([256, 8], [7, 7]).init(&Device::default());
        assert!(!tap_shaped(&wide));
    }
}
