//! An auxiliary translation loss for short runs: the mean distance between each hypothesis'
//! model centroid, `R_i m̄ + p_i + t_i`, and the target's, `ȳ = R_gt m̄ + t_gt`.
//!
//! Why: ADD's gradient on `t_i` is `mean_j e_ij / |e_ij|`, a mean of unit vectors that nearly
//! cancel while the rotation is still wrong, so DenseFusion's translation waits for its
//! rotation. This term gives the translation a full-strength gradient from the first step.
//! It is well defined for symmetric objects (a symmetry maps m̄ to itself). Not part of
//! DenseFusion: its weight is 0 in the `linemod` and `ycb` presets.

use burn::prelude::*;
use pam_infer::model::PoseOutput;

use super::{point_distances, quaternion_to_matrix, single_cloud};

/// `mean_i |R_i m̄ + p_i + t_i - ȳ|`, metres, `[1]`, with a gradient to the rotation and
/// translation outputs; shapes as in [`super::estimator_loss`].
pub fn centroid_loss(
    out: &PoseOutput,
    points: Tensor<3>,
    model_points: Tensor<3>,
    target: Tensor<3>,
) -> Tensor<1> {
    const F: &str = "centroid_loss";
    let points = single_cloud(points.detach(), F, "points");
    let model = single_cloud(model_points.detach(), F, "model_points");
    let target = single_cloud(target.detach(), F, "target");
    let [n, _] = points.dims();
    let rotation = quaternion_to_matrix(out.rotation.clone().reshape([n, 4])); // [N, 3, 3]
    let stacked = rotation.permute([2, 0, 1]).reshape([3, 3 * n]);
    let rotated_centroid = model.mean_dim(0).matmul(stacked).reshape([n, 3]); // R_i m̄
    let predicted = rotated_centroid + points + out.translation.clone().reshape([n, 3]);
    point_distances(predicted, target.mean_dim(0)).mean()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output(rotation: [f32; 4], translation: [f32; 3], n: usize, dev: &Device) -> PoseOutput {
        let rows = |v: &[f32]| Tensor::<1>::from_floats(v, dev).reshape([1, 1, v.len()]);
        PoseOutput {
            rotation: rows(&rotation).repeat_dim(1, n),
            translation: rows(&translation).repeat_dim(1, n),
            confidence: Tensor::ones([1, n, 1], dev),
            embedding: Tensor::zeros([1, 1, n], dev),
        }
    }

    #[test]
    fn is_the_distance_between_the_centroids() {
        let dev = Device::default();
        let model = Tensor::<3>::from_floats([[[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]], &dev);
        let points = Tensor::<3>::from_floats([[[0.0, 0.0, 0.5], [0.0, 0.0, 0.7]]], &dev);
        // Target: the identity pose at (0, 0, 0.6): centroid (0.05, 0.05, 0.6).
        let target =
            model.clone() + Tensor::<1>::from_floats([0.0, 0.0, 0.6], &dev).reshape([1, 1, 3]);
        // A half turn about z moves m̄ to (-0.05, -0.05, 0); offsets 0.1 m along z.
        let out = output([0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.1], 2, &dev);
        let loss = centroid_loss(&out, points, model, target).into_scalar::<f32>();
        // Hypotheses' centroids: (-0.05, -0.05, 0.6) and (-0.05, -0.05, 0.8).
        let expected = (0.02f32.sqrt() + (0.02f32 + 0.04).sqrt()) / 2.0;
        assert!((loss - expected).abs() < 1e-6, "{loss} against {expected}");
    }
}
