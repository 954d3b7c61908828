//! Small building blocks shared by the pose networks.
//!
//! [`Pointwise`] is DenseFusion's `Conv1d(kernel_size=1)` written as one matrix product over
//! channels-first point features `[B, C, N]`. burn's `Conv1d` backward is slow on the CPU
//! backends (see docs/infer.md); a plain matmul keeps both the forward and the backward on the
//! backend's GEMM, and keeps PyTorch's weight layout `[out, in]` (its `[out, in, 1]` minus the
//! kernel axis), so DenseFusion checkpoints load without transposes.

use burn::module::Param;
use burn::prelude::*;
use burn::tensor::Distribution;

/// Configuration of a [`Pointwise`] layer.
#[derive(Config, Debug)]
pub struct PointwiseConfig {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
}

impl PointwiseConfig {
    /// PyTorch's default Conv1d initialisation: weight and bias ~ U(-1/sqrt(c_in), 1/sqrt(c_in)).
    pub fn init(&self, device: &Device) -> Pointwise {
        let bound = 1.0 / (self.c_in as f64).sqrt();
        let dist = Distribution::Uniform(-bound, bound);
        Pointwise {
            weight: Param::from_tensor(Tensor::random([self.c_out, self.c_in], dist, device)),
            bias: Param::from_tensor(Tensor::random([self.c_out], dist, device)),
        }
    }
}

/// A 1x1 convolution over points: `y[b, o, n] = sum_i w[o, i] x[b, i, n] + bias[o]`.
#[derive(Module, Debug)]
pub struct Pointwise {
    /// `[out, in]`.
    pub weight: Param<Tensor<2>>,
    /// `[out]`.
    pub bias: Param<Tensor<1>>,
}

impl Pointwise {
    /// `[B, C_in, N] -> [B, C_out, N]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, _, _] = x.dims();
        let [c_out, c_in] = self.weight.dims();
        let w = self
            .weight
            .val()
            .reshape([1, c_out, c_in])
            .expand([b, c_out, c_in]);
        w.matmul(x) + self.bias.val().reshape([1, c_out, 1])
    }

    /// Output channels.
    pub fn c_out(&self) -> usize {
        self.weight.dims()[0]
    }
}

/// PyTorch's `Dropout2d`: zeroes whole channels of `[B, C, H, W]` with probability `p` and scales
/// the rest by `1 / (1 - p)`. Only active while training (on an autodiff device); the identity
/// otherwise, as in PyTorch's eval mode.
pub fn dropout2d(x: Tensor<4>, p: f64) -> Tensor<4> {
    if p <= 0.0 || !x.device().is_autodiff() {
        return x;
    }
    let [b, c, _, _] = x.dims();
    let keep = 1.0 - p;
    let mask = Tensor::<4>::random([b, c, 1, 1], Distribution::Bernoulli(keep), &x.device());
    x * mask / keep
}
