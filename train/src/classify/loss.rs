//! The classification loss: cross-entropy of the logits, with DGCNN's label smoothing
//! (`pytorch/util.py` `cal_loss`): the target puts `1 - eps` on the true class and spreads `eps`
//! evenly over the **other** classes (`eps / (C - 1)` each; PyTorch's own `label_smoothing`
//! spreads it over all `C`). `eps = 0` is the plain cross-entropy PointNet trains with.

use burn::prelude::*;
use burn::tensor::activation::log_softmax;

/// The target distributions of `labels` over `classes`, row-major `[labels.len(), classes]`.
pub fn smoothed_targets(labels: &[usize], classes: usize, smoothing: f64) -> Vec<f32> {
    assert!(classes >= 2, "label smoothing needs at least 2 classes");
    let off = (smoothing / (classes - 1) as f64) as f32;
    let on = (1.0 - smoothing) as f32;
    let mut out = vec![off; labels.len() * classes];
    for (row, &label) in labels.iter().enumerate() {
        assert!(label < classes, "label {label}: expected below {classes}");
        out[row * classes + label] = on;
    }
    out
}

/// `mean over the batch of -sum_c target_c log softmax(logits)_c`, a `[1]` tensor.
///
/// `logits` is `[B, C]`, `labels` the `B` true classes.
pub fn smoothed_cross_entropy(logits: Tensor<2>, labels: &[usize], smoothing: f64) -> Tensor<1> {
    let [b, c] = logits.dims();
    assert_eq!(labels.len(), b, "one label per row of logits [{b}, {c}]");
    let targets = Tensor::<2>::from_data(
        TensorData::new(smoothed_targets(labels, c, smoothing), [b, c]),
        &logits.device(),
    );
    (log_softmax(logits, 1) * targets)
        .sum_dim(1)
        .mean()
        .neg()
        .reshape([1])
}
