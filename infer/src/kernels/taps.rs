//! Nine-tap 3x3 convolutions as matrix products: each kernel tap `(i, j)` is one product of
//! its `[C_out, C_in]` weights with a strided view of the zero-padded input, and the nine are
//! summed (`out[o, y, x] = sum_(i, j) W_ij[o, :] . x_pad[:, y + i d, x + j d]`). The
//! inference forward ([`crate::model::conv`]) and training's backward on flex
//! ([`super::conv_grad`]) both use them.

use burn::prelude::*;
use burn::tensor::ops::PadMode;

/// Enough input channels for their outputs that the tap products beat burn's im2col. With
/// few input channels for as many outputs, the nine partial outputs cost more memory traffic
/// than the im2col copy (measured).
pub fn taps_efficient(c_in: usize, c_out: usize) -> bool {
    c_in >= 256 || c_in >= 2 * c_out
}

/// The convolution of `x` `[B, C_in, H, W]` with the 3x3 `weight` `[C_out, C_in, 3, 3]` at
/// stride 1, padding and dilation `d`, no bias, as nine tap products.
pub fn tap_products(x: Tensor<4>, weight: Tensor<4>, d: usize) -> Tensor<4> {
    let [c_out, c_in, _, _] = weight.dims();
    let taps = weight.permute([2, 3, 0, 1]).reshape([9, c_out, c_in]);
    tap_sum(x, d, |k| tap(&taps, k))
}

/// Block `k` (`[1, C_out, C_in]`) of tap-major weights `[9, C_out, C_in]`.
pub fn tap(taps: &Tensor<3>, k: usize) -> Tensor<3> {
    let [_, c_out, c_in] = taps.dims();
    taps.clone().slice([k..k + 1, 0..c_out, 0..c_in])
}

/// `sum_(i, j) A_ij . x_pad[:, y + i d, x + j d]` over the nine taps, where `A_ij` is
/// `weights(3 i + j)` (`[1, C_out, C_in]`): the tap products with the weights given per tap.
pub fn tap_sum(x: Tensor<4>, d: usize, weights: impl Fn(usize) -> Tensor<3>) -> Tensor<4> {
    let [b, _, h, w] = x.dims();
    let windows = TapWindows::new(x, d);
    let mut sum: Option<Tensor<3>> = None;
    for k in 0..9 {
        let part = weights(k).matmul(windows.window(k));
        sum = Some(match sum {
            None => part,
            Some(s) => s + part,
        });
    }
    let sum = sum.expect("nine taps");
    let c_out = sum.dims()[1];
    sum.reshape([b, c_out, h, windows.wide])
        .slice([0..b, 0..c_out, 0..h, 0..w])
}

/// An input `[B, C, H, W]` zero-padded by `d` on every side (plus one row at the bottom, so
/// that the last tap's range stays inside the buffer) and flattened with width `wide = W + 2d`:
/// tap `(i, j)` reads the contiguous range of `H wide` values starting at `i d wide + j d` of
/// every channel row.
pub struct TapWindows {
    padded: Tensor<3>,
    d: usize,
    /// The padded width, `W + 2d`.
    pub wide: usize,
    /// The length of each window, `H wide`: the output pixels with the `2d` padding columns.
    pub len: usize,
}

impl TapWindows {
    pub fn new(x: Tensor<4>, d: usize) -> Self {
        let [b, c, h, w] = x.dims();
        let wide = w + 2 * d;
        let rows = h + 2 * d + 1;
        let padded = x
            .pad((d, d, d, d + 1), PadMode::Constant(0.0))
            .reshape([b, c, rows * wide]);
        TapWindows {
            padded,
            d,
            wide,
            len: h * wide,
        }
    }

    /// Tap `k = 3 i + j`'s window, `[B, C, H wide]`.
    pub fn window(&self, k: usize) -> Tensor<3> {
        let [b, c, _] = self.padded.dims();
        let start = (k / 3) * self.d * self.wide + (k % 3) * self.d;
        self.padded
            .clone()
            .slice([0..b, 0..c, start..start + self.len])
    }
}
