//! The segmentation loss (DenseFusion's `vanilla_segmentation/loss.py`): cross-entropy of the
//! per-pixel class logits, averaged over every pixel, as PyTorch's `CrossEntropyLoss` on
//! `[B, C, H, W]` logits.
//!
//! Written as `log_softmax` over the class axis and a gather of the target class: burn's
//! `CrossEntropyLoss` takes `[N, C]` logits only, and reshaping `[B, C, H, W]` into it would
//! need a permute of the largest tensor of the step.

use burn::prelude::*;
use burn::tensor::activation::log_softmax;

/// `-sum over pixels of log softmax(logits)[label]`, a `[1]` tensor.
///
/// `logits` is `[B, C, H, W]`, `labels` `[B, H, W]` with values in `0..C`.
pub fn cross_entropy_sum(logits: Tensor<4>, labels: Tensor<3, Int>) -> Tensor<1> {
    let [b, _, h, w] = logits.dims();
    assert_eq!(
        labels.dims(),
        [b, h, w],
        "labels must be [B, H, W] = [{b}, {h}, {w}] for logits {:?}",
        logits.dims()
    );
    log_softmax(logits, 1)
        .gather(1, labels.unsqueeze_dim::<4>(1))
        .sum()
        .neg()
}

/// The mean cross-entropy over all `B * H * W` pixels, a `[1]` tensor.
pub fn cross_entropy(logits: Tensor<4>, labels: Tensor<3, Int>) -> Tensor<1> {
    let [b, _, h, w] = logits.dims();
    cross_entropy_sum(logits, labels) / (b * h * w) as f32
}

/// The class-weighted cross-entropy of PyTorch's `CrossEntropyLoss(weight=...)` as its two sums:
/// `(sum over pixels of w[label] * -log softmax(logits)[label], sum over pixels of w[label])`,
/// whose ratio is the weighted mean, plus the plain sum of [`cross_entropy_sum`] (for the
/// reported loss). `weights` is `[C]`.
pub fn weighted_cross_entropy_sums(
    logits: Tensor<4>,
    labels: Tensor<3, Int>,
    weights: &Tensor<1>,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let [b, _, h, w] = logits.dims();
    let nll = log_softmax(logits, 1)
        .gather(1, labels.clone().unsqueeze_dim::<4>(1))
        .neg();
    let pixel_weights = weights
        .clone()
        .select(0, labels.reshape([b * h * w]))
        .reshape([b, 1, h, w]);
    let plain = nll.clone().sum();
    let weighted = (nll * pixel_weights.clone()).sum();
    (weighted, pixel_weights.sum(), plain)
}

#[cfg(test)]
mod weighted_tests {
    use super::*;

    #[test]
    fn weights_of_one_give_the_plain_sum_and_weights_scale_their_class() {
        let device = Device::flex();
        let logits = Tensor::<4>::from_floats([[[[2.0, 0.0]], [[0.0, 1.0]]]], &device);
        let labels = Tensor::<3, Int>::from_ints([[[0, 1]]], &device);
        let plain = cross_entropy_sum(logits.clone(), labels.clone()).into_scalar::<f32>();
        let ones = Tensor::<1>::from_floats([1.0, 1.0], &device);
        let (w, n, p) = weighted_cross_entropy_sums(logits.clone(), labels.clone(), &ones);
        assert!((w.into_scalar::<f32>() - plain).abs() < 1e-6);
        assert_eq!(n.into_scalar::<f32>(), 2.0);
        assert!((p.into_scalar::<f32>() - plain).abs() < 1e-6);
        // Label 1's term alone, times 3: nll of pixel 1 is log(1 + e^-1).
        let (w, n, _) = weighted_cross_entropy_sums(
            logits,
            labels,
            &Tensor::<1>::from_floats([0.0, 3.0], &device),
        );
        let expected = 3.0 * (1.0f32 + (-1.0f32).exp()).ln();
        assert!((w.into_scalar::<f32>() - expected).abs() < 1e-5);
        assert_eq!(n.into_scalar::<f32>(), 3.0);
    }
}
