//! The estimator's loss (DenseFusion `lib/loss.py`): every input point i proposes a pose
//! (R_i, p_i + t_i); its distance D_i is ADD over the model points (or ADD-S with each predicted
//! point matched to its nearest target point, for symmetric objects), and the loss is
//! `mean_i (D_i c_i - w log c_i)` with the point's confidence c_i.
//!
//! The N x M predicted points are laid out `[M, N, 3]` so that all hypotheses come from one
//! matrix product `model [M, 3] @ [3, 3N]`; there is no per-point host loop.

use burn::prelude::*;
use pam_infer::model::PoseOutput;

use super::{nearest, point_distances, quaternion_to_matrix, single_cloud};

/// The estimator loss of one sample, with the most confident hypothesis' side outputs.
#[derive(Debug, Clone)]
pub struct EstimatorLoss {
    /// `mean_i (D_i c_i - w log c_i)`, `[1]`, with a gradient to the rotation, translation and
    /// confidence outputs.
    pub loss: Tensor<1>,
    /// pam's centroid term (not DenseFusion's; the trainer adds it with
    /// `centroid_loss_weight`): `mean_i |R_i m̄ + p_i + t_i - ȳ|`, the distance between each
    /// hypothesis' model centroid and the target's, metres, `[1]`, with a gradient to the
    /// rotation and translation outputs. ADD's gradient on `t_i` is a mean of unit vectors
    /// that nearly cancel while the rotation is still wrong; this term's does not. A symmetry
    /// maps m̄ to itself, so it holds for symmetric objects too.
    pub centroid_m: Tensor<1>,
    /// D at the most confident point, metres, `[1]`, detached: what DenseFusion reports.
    pub distance_m: Tensor<1>,
    /// The most confident point's index, `[1]` (the first one on ties, as `torch.max`).
    pub best: Tensor<1, Int>,
    /// The input cloud in that hypothesis' object frame, `R*ᵀ (p - t*)`, `[1, N, 3]`, metres,
    /// detached.
    pub new_points: Tensor<3>,
    /// The target in that frame, `R*ᵀ (y - t*)`, `[1, M, 3]`, metres, detached.
    pub new_target: Tensor<3>,
}

/// DenseFusion's estimator loss for one sample.
///
/// - `out`: the estimator's outputs for this sample, rotation `[1, N, 4]` (unnormalised
///   w, x, y, z), translation `[1, N, 3]` (metres, offsets from the points), confidence
///   `[1, N, 1]` in (0, 1);
/// - `points`: the input cloud `[1, N, 3]`, camera frame, metres;
/// - `model_points`: `[1, M, 3]`, object frame, metres;
/// - `target`: `[1, M, 3]`, `R_gt m + t_gt` for the same model points, metres;
/// - `w`: the confidence regulariser (0.015 in DenseFusion, decayed during training);
/// - `symmetric`: ADD-S instead of ADD.
///
/// As in the reference there is no clamp on c: a confidence of 0 gives an infinite loss.
///
/// # Panics
/// When the shapes are not as above.
pub fn estimator_loss(
    out: &PoseOutput,
    points: Tensor<3>,
    model_points: Tensor<3>,
    target: Tensor<3>,
    w: f64,
    symmetric: bool,
) -> EstimatorLoss {
    const F: &str = "estimator_loss";
    let points = single_cloud(points.detach(), F, "points");
    let model = single_cloud(model_points.detach(), F, "model_points");
    let target = single_cloud(target.detach(), F, "target");
    let [n, _] = points.dims();
    let [m, _] = model.dims();
    let [m_target, _] = target.dims();
    assert_eq!(
        m, m_target,
        "{F}: model_points has {m} points but target has {m_target}"
    );
    let expect = |t: &Tensor<3>, c: usize, name: &str| {
        assert_eq!(
            t.dims(),
            [1, n, c],
            "{F}: out.{name} must be [1, {n}, {c}] for {n} points"
        );
    };
    expect(&out.rotation, 4, "rotation");
    expect(&out.translation, 3, "translation");
    expect(&out.confidence, 1, "confidence");

    let rotation = quaternion_to_matrix(out.rotation.clone().reshape([n, 4])); // [N, 3, 3]
    let origin = points.clone() + out.translation.clone().reshape([n, 3]); // p_i + t_i
    // columns (i, a) of `stacked` hold row a of R_i, so model @ stacked gives R_i m_j.
    let stacked = rotation.clone().permute([2, 0, 1]).reshape([3, 3 * n]);
    let predicted = model.matmul(stacked).reshape([m, n, 3]) + origin.clone().unsqueeze_dim(0);
    let matched = if symmetric {
        nearest::matched_targets(predicted.clone().reshape([m * n, 3]), target.clone())
            .reshape([m, n, 3])
    } else {
        target.clone().unsqueeze_dim(1) // [M, 1, 3], broadcast over the hypotheses
    };
    // The mean over the model points of R_i m_j + p_i + t_i is R_i m̄ + p_i + t_i.
    let centroid_m = point_distances(
        predicted.clone().mean_dim(0).reshape([n, 3]),
        target.clone().mean_dim(0),
    )
    .mean();
    let distances = point_distances(predicted, matched).mean_dim(0).reshape([n]); // D_i

    let confidence = out.confidence.clone().reshape([n]);
    let loss = (distances.clone() * confidence.clone() - confidence.clone().log() * w).mean();

    let best = confidence.detach().argmax(0);
    let distance_m = distances.detach().select(0, best.clone());
    let r_best = rotation.detach().select(0, best.clone()).reshape([3, 3]);
    let t_best = origin.detach().select(0, best.clone()); // [1, 3]
    // Row vectors: R*ᵀ (p - t*) is (p - t*) @ R*.
    let new_points = (points - t_best.clone()).matmul(r_best.clone());
    let new_target = (target - t_best).matmul(r_best);
    EstimatorLoss {
        loss,
        centroid_m,
        distance_m,
        best,
        new_points: new_points.unsqueeze_dim(0),
        new_target: new_target.unsqueeze_dim(0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centroid_term_is_the_distance_between_the_centroids() {
        let dev = Device::default();
        let rows = |v: &[f32], n: usize| {
            Tensor::<1>::from_floats(v, &dev)
                .reshape([1, 1, v.len()])
                .repeat_dim(1, n)
        };
        let model = Tensor::<3>::from_floats([[[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]], &dev);
        let points = Tensor::<3>::from_floats([[[0.0, 0.0, 0.5], [0.0, 0.0, 0.7]]], &dev);
        // Target: the identity pose at (0, 0, 0.6): centroid (0.05, 0.05, 0.6).
        let target =
            model.clone() + Tensor::<1>::from_floats([0.0, 0.0, 0.6], &dev).reshape([1, 1, 3]);
        // A half turn about z moves m̄ to (-0.05, -0.05, 0); offsets 0.1 m along z.
        let out = PoseOutput {
            rotation: rows(&[0.0, 0.0, 0.0, 1.0], 2),
            translation: rows(&[0.0, 0.0, 0.1], 2),
            confidence: Tensor::ones([1, 2, 1], &dev),
            embedding: Tensor::zeros([1, 1, 2], &dev),
        };
        let l = estimator_loss(&out, points, model, target, 0.015, false);
        let got = l.centroid_m.into_scalar::<f32>();
        // Hypotheses' centroids: (-0.05, -0.05, 0.6) and (-0.05, -0.05, 0.8).
        let expected = (0.02f32.sqrt() + (0.02f32 + 0.04).sqrt()) / 2.0;
        assert!((got - expected).abs() < 1e-6, "{got} against {expected}");
    }
}
