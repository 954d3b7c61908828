//! The refiner's loss (DenseFusion `lib/loss_refiner.py`): the refiner's one pose correction (R, t)
//! is scored by ADD over the model points, or ADD-S (nearest target point) for symmetric objects.
//! The target is already in the previous estimate's frame, so the prediction is `R m + t` with no
//! input point added.

use burn::prelude::*;

use super::{nearest, point_distances, quaternion_to_matrix, single_cloud};

/// The refiner loss of one sample, with the next iteration's inputs.
#[derive(Debug, Clone)]
pub struct RefinerLoss {
    /// `mean_j |R m_j + t - y_j|` (ADD, or ADD-S when symmetric), metres, `[1]`, with a
    /// gradient to q and t.
    pub loss: Tensor<1>,
    /// The input cloud in the refined frame, `Rᵀ (p - t)`, `[1, N, 3]`, metres, detached.
    pub new_points: Tensor<3>,
    /// The target in the refined frame, `Rᵀ (y - t)`, `[1, M, 3]`, metres, detached.
    pub new_target: Tensor<3>,
}

/// DenseFusion's refiner loss for one sample.
///
/// - `q`: the refiner's quaternion `[1, 4]` (unnormalised w, x, y, z);
/// - `t`: its translation `[1, 3]`, metres;
/// - `model_points`: `[1, M, 3]`, object frame, metres;
/// - `target`: `[1, M, 3]`, the target in the current estimate's frame, metres;
/// - `points`: the refiner's input cloud `[1, N, 3]`, metres;
/// - `symmetric`: ADD-S instead of ADD (DenseFusion always uses it for symmetric objects in
///   the refiner).
///
/// # Panics
/// When the shapes are not as above.
pub fn refiner_loss(
    q: Tensor<2>,
    t: Tensor<2>,
    model_points: Tensor<3>,
    target: Tensor<3>,
    points: Tensor<3>,
    symmetric: bool,
) -> RefinerLoss {
    const F: &str = "refiner_loss";
    assert_eq!(q.dims(), [1, 4], "{F}: q must be [1, 4] (w, x, y, z)");
    assert_eq!(t.dims(), [1, 3], "{F}: t must be [1, 3] (metres)");
    let model = single_cloud(model_points.detach(), F, "model_points");
    let target = single_cloud(target.detach(), F, "target");
    let points = single_cloud(points.detach(), F, "points");
    let [m, _] = model.dims();
    let [m_target, _] = target.dims();
    assert_eq!(
        m, m_target,
        "{F}: model_points has {m} points but target has {m_target}"
    );

    let rotation = quaternion_to_matrix(q).reshape([3, 3]);
    // Row vectors: R m + t is m @ Rᵀ + t.
    let predicted = model.matmul(rotation.clone().transpose()) + t.clone();
    let matched = if symmetric {
        nearest::matched_targets(predicted.clone(), target.clone())
    } else {
        target.clone()
    };
    let loss = point_distances(predicted, matched).mean();

    let (r, t) = (rotation.detach(), t.detach());
    let new_points = (points - t.clone()).matmul(r.clone());
    let new_target = (target - t).matmul(r);
    RefinerLoss {
        loss,
        new_points: new_points.unsqueeze_dim(0),
        new_target: new_target.unsqueeze_dim(0),
    }
}
