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

/// `x [B, K * per, N]` -> the rows of object `obj[b]`, transposed to `[B, N, per]`: the
/// per-object heads of the estimator and the refiner.
pub(crate) fn select_object(x: Tensor<3>, obj: Tensor<1, Int>, k: usize) -> Tensor<3> {
    let [b, c, n] = x.dims();
    let per = c / k;
    let index = obj.reshape([b, 1, 1, 1]).expand([b, 1, per, n]);
    x.reshape([b, k, per, n])
        .gather(1, index)
        .reshape([b, per, n])
        .swap_dims(1, 2)
}

/// PyTorch's `Dropout2d`: zeroes whole channels of `[B, C, H, W]` with probability `p` and scales
/// the rest by `1 / (1 - p)`. Only active while training (on an autodiff device); the identity
/// otherwise, as in PyTorch's eval mode. The channel mask comes from the calling thread's
/// [`dropout_stream`] when one is open, else from the device's generator.
pub fn dropout2d(x: Tensor<4>, p: f64) -> Tensor<4> {
    if p <= 0.0 || !x.device().is_autodiff() {
        return x;
    }
    let [b, c, _, _] = x.dims();
    let keep = 1.0 - p;
    let device = x.device();
    let mask = match stream_mask(b * c, keep) {
        Some(bits) => Tensor::<4>::from_data(TensorData::new(bits, [b, c, 1, 1]), &device),
        None => Tensor::<4>::random([b, c, 1, 1], Distribution::Bernoulli(keep), &device),
    };
    x * mask / keep
}

thread_local! {
    static DROPOUT_STREAM: std::cell::RefCell<Option<rand_chacha::ChaCha8Rng>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `f` with the thread's dropout masks drawn on the host from a generator seeded with
/// `seed`, then restores the previous stream. A training step that opens one per unit of work
/// draws the same masks whichever device or thread runs it, and whatever ran before it: the
/// device generators are global to a backend and shared by every thread using it.
pub fn dropout_stream<R>(seed: u64, f: impl FnOnce() -> R) -> R {
    use rand::SeedableRng;
    let previous = DROPOUT_STREAM.with(|s| {
        s.borrow_mut()
            .replace(rand_chacha::ChaCha8Rng::seed_from_u64(seed))
    });
    // Restored on unwind too, so a panicking step leaves no stream behind.
    struct Restore(Option<rand_chacha::ChaCha8Rng>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let previous = self.0.take();
            DROPOUT_STREAM.with(|s| *s.borrow_mut() = previous);
        }
    }
    let _restore = Restore(previous);
    f()
}

/// `n` Bernoulli(`keep`) draws as 0.0 / 1.0 from the open stream, if any.
fn stream_mask(n: usize, keep: f64) -> Option<Vec<f32>> {
    use rand::RngExt;
    DROPOUT_STREAM.with(|s| {
        s.borrow_mut().as_mut().map(|rng| {
            (0..n)
                .map(|_| f32::from(u8::from(rng.random_bool(keep))))
                .collect()
        })
    })
}
