//! Training's same-size 3x3 convolutions on burn-flex, with their own backward.
//!
//! burn's autodiff convolution computes the weight gradient as a convolution that takes the
//! input channels as the batch and the output gradient as a `H x W` kernel, and the input
//! gradient as a transposed convolution. On flex both run through im2col, and together they
//! were the largest part of a training step (docs/train.md). Here, by map size:
//!
//! - maps up to [`IM2COL_MAX_PIXELS`] (the encoder's 15x20 stages): one im2col matrix and one
//!   matrix product per sample for the forward and for each gradient
//!   ([`super::conv_im2col`]), at every dilation;
//! - larger maps: one product per kernel tap, as the forward of [`crate::model::conv`] computes it:
//!   - weight gradient of tap `(i, j)`: `dY . X_ij^T`, one `[C_out, P] x [P, C_in]` product,
//!     where `X_ij` is the padded input's window that the tap reads in the forward (`P` the
//!     output pixels, counted with the `2d` padding columns, whose `dY` is zero);
//!   - input gradient: at stride 1 the transposed convolution is the convolution of `dY` with
//!     the kernel flipped in both axes and its channel axes swapped, at the same padding; it
//!     goes through the same forward.
//!
//! The operation is registered with burn's autodiff through a backend extension (the
//! `#[backend_extension]` route burn 0.22 provides for custom backward passes). Other backends
//! keep burn's convolution: [`crate::model::conv::conv2d`] only calls [`tap_conv`] for tensors on
//! flex under autodiff, and dilated kernels only on maps that take the im2col kernels
//! (docs/train.md has the measurements). The module exists with the crate's `autodiff`
//! feature, which the train crate enables.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{
    Autodiff, BackendTensor, Dispatch, DispatchKindConversion, DispatchTensor, DispatchTensorKind,
    Flex, backend_extension,
};
use burn::prelude::*;
use burn::tensor::DType;
use burn::tensor::ops::{ConvOptions, PadMode};

use super::conv_im2col::{self, Conv3x3};
use super::taps::{TapWindows, tap, tap_sum, taps_efficient};

/// The extension: a 3x3 convolution at stride 1, padding and dilation `dilation`, one group,
/// no bias.
#[backend_extension(Flex, Autodiff)]
pub trait TapConvBackend: burn::backend::Backend {
    fn tap_conv3x3(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        dilation: usize,
    ) -> FloatTensor<Self>;
}

/// Whether `x` is a flex tensor under autodiff, the only case [`tap_conv`] serves.
pub fn on_autodiff_flex(x: &Tensor<4>) -> bool {
    let kind = x.clone().into_dispatch().kind;
    #[allow(unreachable_patterns)]
    match kind {
        DispatchTensorKind::Autodiff(inner) => matches!(*inner, DispatchTensorKind::Flex(_)),
        _ => false,
    }
}

/// `conv2d(x, weight)` at stride 1, padding = dilation = `dilation`, with this module's
/// backward: im2col kernels on maps up to [`IM2COL_MAX_PIXELS`], tap products on larger ones.
/// `x` must be on flex under autodiff ([`on_autodiff_flex`]).
pub fn tap_conv(x: Tensor<4>, weight: Tensor<4>, dilation: usize) -> Tensor<4> {
    Tensor::from_dispatch(<Dispatch as TapConvBackend>::tap_conv3x3(
        x.into_dispatch(),
        weight.into_dispatch(),
        dilation,
    ))
}

fn wrap<const D: usize>(p: FloatTensor<Flex>) -> Tensor<D> {
    Tensor::from_dispatch(
        <DispatchTensor as DispatchKindConversion<Flex>>::from_backend(BackendTensor::Float(p)),
    )
}

fn unwrap<const D: usize>(t: Tensor<D>) -> FloatTensor<Flex> {
    <DispatchTensor as DispatchKindConversion<Flex>>::try_into_backend(t.into_dispatch())
        .expect("a flex tensor")
        .float()
}

/// `t` in row-major memory. The products below run on flex's strided GEMM, which is slow when
/// neither stride of an operand is 1, as in a permuted view of the weights.
fn contiguous<const D: usize>(t: Tensor<D>) -> Tensor<D> {
    wrap(unwrap(t).to_contiguous())
}

/// The weights tap-major and contiguous, `[9, C_out, C_in]`: tap `(i, j)` is block `3 i + j`.
fn tap_weights(weight: Tensor<4>) -> Tensor<3> {
    let [c_out, c_in, _, _] = weight.dims();
    contiguous(weight.permute([2, 3, 0, 1]).reshape([9, c_out, c_in]))
}

fn flex_conv(x: Tensor<4>, weight: Tensor<4>, d: usize) -> Tensor<4> {
    burn::tensor::module::conv2d(x, weight, None, ConvOptions::new([1, 1], [d, d], [d, d], 1))
}

/// The forward on plain flex tensors: the tap products where they are efficient, flex's
/// im2col convolution otherwise.
pub(crate) fn forward(x: Tensor<4>, weight: Tensor<4>, dilation: usize) -> Tensor<4> {
    let [c_out, c_in, _, _] = weight.dims();
    if taps_efficient(c_in, c_out) {
        let taps = tap_weights(weight);
        tap_sum(x, dilation, |k| tap(&taps, k))
    } else {
        flex_conv(x, weight, dilation)
    }
}

/// The input gradient: `dY` convolved with the kernel flipped in both axes and its channel
/// axes swapped. Flipped, tap `(i, j)` takes the weights of tap `(2 - i, 2 - j)`, transposed.
pub(crate) fn input_grad(grad: Tensor<4>, weight: Tensor<4>, dilation: usize) -> Tensor<4> {
    let [c_out, c_in, _, _] = weight.dims();
    if taps_efficient(c_out, c_in) {
        let taps = tap_weights(weight);
        tap_sum(grad, dilation, |k| tap(&taps, 8 - k).swap_dims(1, 2))
    } else {
        let flipped = weight.swap_dims(0, 1).flip([2, 3]);
        flex_conv(grad, contiguous(flipped), dilation)
    }
}

/// The weight gradient `[C_out, C_in, 3, 3]`: per tap, `dY` (widened to the padded width with
/// zeros) times the transposed window of the padded input that the tap reads, summed over the
/// batch. (One product with the nine windows side by side, `[C_out, P] x [P, 9 C_in]`, was
/// slower on most of the encoder's shapes: the copy costs more than the longer product saves.)
pub(crate) fn weight_grad(x: Tensor<4>, grad: Tensor<4>, dilation: usize) -> Tensor<4> {
    let [b, c_in, _, _] = x.dims();
    let c_out = grad.dims()[1];
    let windows = TapWindows::new(x, dilation);
    let grad = grad
        .pad((0, 2 * dilation, 0, 0), PadMode::Constant(0.0))
        .reshape([b, c_out, windows.len]);
    let taps: Vec<Tensor<3>> = (0..9)
        .map(|k| {
            let per_sample = grad.clone().matmul(windows.window(k).swap_dims(1, 2));
            per_sample.sum_dim(0)
        })
        .collect();
    let taps = Tensor::cat(taps, 0).reshape([3, 3, c_out, c_in]);
    contiguous(taps.permute([2, 3, 0, 1]))
}

/// The largest map, in output pixels, whose convolutions take the
/// [`im2col`](super::conv_im2col) kernels; larger maps take the tap products. Measured per
/// convolution, forward and both gradients, on the full and the CPU-sized encoders
/// (docs/train.md): im2col is faster on every map up to 15x20 (300 pixels), at every channel
/// count and dilation there, and on 24x24 with few input channels; the tap products are
/// faster from 30x40 (1,200 pixels) up, where the im2col matrix, nine times the input, no
/// longer stays in the caches.
pub const IM2COL_MAX_PIXELS: usize = 512;

/// Whether an `h x w` map's convolutions take the im2col kernels ([`IM2COL_MAX_PIXELS`]).
pub fn im2col_sized(h: usize, w: usize) -> bool {
    h * w <= IM2COL_MAX_PIXELS
}

/// A flex tensor's values, contiguous (copied only if they are not already).
fn values(t: &FloatTensor<Flex>) -> FloatTensor<Flex> {
    t.to_contiguous()
}

fn slice(t: &FloatTensor<Flex>) -> &[f32] {
    t.as_slice::<f32>().expect("a contiguous f32 tensor")
}

/// f32 tensors of the im2col-sized shapes go to the im2col kernels.
fn im2col_case(x: &FloatTensor<Flex>, weight: &FloatTensor<Flex>, d: usize) -> Option<Conv3x3> {
    let f32s = x.dtype() == DType::F32 && weight.dtype() == DType::F32;
    let [batch, c_in, h, w] = x.layout().shape().dims::<4>();
    let c_out = weight.layout().shape().dims::<4>()[0];
    let s = Conv3x3 {
        batch,
        c_in,
        c_out,
        h,
        w,
        d,
    };
    (f32s && im2col_sized(h, w)).then_some(s)
}

/// The weight `[C_out, C_in, 3, 3]` as the `[C_out, 9 C_in]` matrix it is in memory.
fn weight_matrix(weight: FloatTensor<Flex>) -> Tensor<2> {
    let [c_out, c_in, _, _] = weight.layout().shape().dims::<4>();
    wrap::<4>(weight).reshape([c_out, 9 * c_in])
}

impl TapConvBackend for Flex {
    fn tap_conv3x3(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        dilation: usize,
    ) -> FloatTensor<Self> {
        if let Some(s) = im2col_case(&x, &weight, dilation) {
            let x = values(&x);
            return unwrap(conv_im2col::forward(&s, slice(&x), weight_matrix(weight)));
        }
        unwrap(forward(wrap(x), wrap(weight), dilation))
    }
}

#[derive(Debug)]
struct TapConvBackward;

impl Backward<Flex, 2> for TapConvBackward {
    /// The input, the weights and the dilation.
    type State = (FloatTensor<Flex>, FloatTensor<Flex>, usize);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_weight] = ops.parents;
        let grad: Tensor<4> = wrap(grads.consume::<Flex>(&ops.node));
        let (x, weight, dilation) = ops.state;
        // The same choice of kernels as the forward made for these tensors.
        let im2col = im2col_case(&x, &weight, dilation);
        if let Some(node) = node_x {
            let dx = match &im2col {
                Some(s) => conv_im2col::input_grad(s, grad.clone(), weight_matrix(weight)),
                None => input_grad(grad.clone(), wrap(weight), dilation),
            };
            grads.register::<Flex>(node.id, unwrap(dx));
        }
        if let Some(node) = node_weight {
            let dw = match &im2col {
                Some(s) => {
                    let x = values(&x);
                    let dw = conv_im2col::weight_grad(s, slice(&x), grad);
                    dw.reshape([s.c_out, s.c_in, 3, 3])
                }
                None => weight_grad(wrap(x), grad, dilation),
            };
            grads.register::<Flex>(node.id, unwrap(dw));
        }
    }
}

impl<C: CheckpointStrategy> TapConvBackend for Autodiff<Flex, C> {
    fn tap_conv3x3(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        dilation: usize,
    ) -> FloatTensor<Self> {
        match TapConvBackward
            .prepare::<C>([x.node(), weight.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let x = x.primitive().clone();
                let weight = weight.primitive().clone();
                let out = Flex::tap_conv3x3(x.clone(), weight.clone(), dilation);
                prep.finish((x, weight, dilation), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::tap_conv3x3(
                x.into_primitive(),
                weight.into_primitive(),
                dilation,
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::nn::PaddingConfig2d;
    use burn::nn::conv::{Conv2d, Conv2dConfig};
    use burn::prelude::*;
    use burn::tensor::Distribution;

    use super::{im2col_sized, on_autodiff_flex, tap_conv};
    use crate::model::conv::{conv2d, gradients};

    fn max_diff<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> f32 {
        (a - b).abs().max().into_scalar()
    }

    fn max_abs<const D: usize>(a: Tensor<D>) -> f32 {
        a.abs().max().into_scalar()
    }

    /// Forward and all three gradients against burn's autodiff convolution, for maps on both
    /// sides of the im2col rule (512 and 513 pixels among them) and, above it, channel counts
    /// on both sides of the tap rule (forward and input gradient each), dilations 1, 2 and 4,
    /// batches of two, maps narrower than the dilated kernel, and inputs that are transposed
    /// views. Each case goes through [`conv2d`] where it routes to the extension (every
    /// undilated map, and dilated ones up to the im2col rule), else through [`tap_conv`] itself.
    #[test]
    fn gradients_match_burn_convolution() {
        let device = Device::flex().autodiff();
        let _rng = crate::device_rng::seeded(&device, 7);
        // (c_in, c_out, dilation, bias, [batch, h, w], im2col kernels)
        let cases = [
            (8, 8, 1, true, [1, 6, 7], true),
            (32, 16, 2, false, [2, 5, 6], true),
            (256, 8, 4, true, [1, 3, 9], true),
            (8, 8, 4, false, [1, 5, 3], true),
            (16, 40, 1, true, [2, 4, 4], true),
            (8, 8, 1, true, [1, 16, 32], true),
            (8, 8, 1, true, [1, 19, 27], false),
            (8, 8, 1, true, [1, 24, 24], false),
            (32, 16, 2, false, [2, 20, 30], false),
            (300, 16, 1, false, [1, 20, 30], false),
        ];
        for (i, (c_in, c_out, d, bias, [b, h, w], small)) in cases.into_iter().enumerate() {
            assert_eq!(im2col_sized(h, w), small, "{h}x{w}");
            let conv: Conv2d = Conv2dConfig::new([c_in, c_out], [3, 3])
                .with_dilation([d, d])
                .with_padding(PaddingConfig2d::Explicit(d, d, d, d))
                .with_bias(bias)
                .init(&device);
            let normal = Distribution::Normal(0.0, 1.0);
            let x = if i % 2 == 1 {
                Tensor::<4>::random([b, c_in, w, h], normal, &device).swap_dims(2, 3)
            } else {
                Tensor::<4>::random([b, c_in, h, w], normal, &device)
            };
            let r = Tensor::<4>::random([b, c_out, h, w], normal, &device);
            assert!(on_autodiff_flex(&x));
            let run = |ours: bool| {
                gradients(&conv, &x, &r, |x| {
                    if !ours {
                        conv.forward(x)
                    } else if d == 1 || small {
                        conv2d(&conv, x)
                    } else {
                        let out = tap_conv(x, conv.weight.val(), d);
                        match &conv.bias {
                            Some(b) => out + b.val().reshape([1, -1, 1, 1]),
                            None => out,
                        }
                    }
                })
            };
            let (y0, gx0, gw0, gb0) = run(false);
            let (y1, gx1, gw1, gb1) = run(true);
            let case = format!("{c_in}->{c_out} d{d} batch {b} {h}x{w}");
            let tol = |t: f32| 1e-5 * (1.0 + t);
            let e = max_diff(y1, y0.clone());
            assert!(e < tol(max_abs(y0)), "{case}: forward {e}");
            let e = max_diff(gx1, gx0.clone());
            assert!(e < tol(max_abs(gx0)), "{case}: input gradient {e}");
            assert_eq!(gw1.dims(), [c_out, c_in, 3, 3]);
            let e = max_diff(gw1, gw0.clone());
            assert!(e < tol(max_abs(gw0)), "{case}: weight gradient {e}");
            if let (Some(a), Some(b)) = (gb1, gb0) {
                let e = max_diff(a, b.clone());
                assert!(e < tol(max_abs(b)), "{case}: bias gradient {e}");
            }
        }
    }

    /// Without autodiff, or on another path than flex, nothing routes to the extension.
    #[test]
    fn only_autodiff_flex_tensors_take_the_extension() {
        let x = Tensor::<4>::zeros([1, 2, 3, 3], &Device::flex());
        assert!(!on_autodiff_flex(&x));
        assert!(on_autodiff_flex(&x.autodiff()));
    }
}
