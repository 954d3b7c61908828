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
