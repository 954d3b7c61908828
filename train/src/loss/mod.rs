//! DenseFusion's training losses (`lib/loss.py`, `lib/loss_refiner.py`), for one sample at a time
//! (batch 1; DenseFusion accumulates gradients over samples instead of batching them).
//!
//! - [`estimator_loss`]: per-point hypotheses scored by ADD (or ADD-S for symmetric objects)
//!   against the target, weighted by the predicted confidences (`loss.py`). Its
//!   [`EstimatorLoss::centroid_m`] is pam's optional translation term for short runs (not
//!   DenseFusion's).
//! - [`refiner_loss`]: ADD (or ADD-S) of the refiner's single pose (`loss_refiner.py`).
//!
//! Both also return the cloud and the target moved into the estimated object frame, detached,
//! as the next refinement iteration's inputs.
//!
//! Units: metres throughout. Model points, targets and the input cloud are data: they are
//! read detached, so the gradient flows only into the network outputs (quaternions,
//! translations, confidences). Where DenseFusion's formulas differ from a literal reading,
//! the functions' docs say so.

pub mod estimator;
pub mod nearest;
pub mod refiner;
pub mod rotation;

pub use estimator::{EstimatorLoss, estimator_loss};
pub use refiner::{RefinerLoss, refiner_loss};
pub use rotation::quaternion_to_matrix;

use burn::prelude::*;

/// Squared distances below this (m²) count as this in [`point_distances`]: the distance there
/// is 1e-12 m instead of 0, and its gradient 0 instead of NaN (torch's `norm` also gives 0 at
/// 0). Far below f32's resolution of any real distance, so values do not move.
const MIN_SQUARED_DISTANCE_M2: f64 = 1e-24;

/// Euclidean distances between matching points along the last axis (size 3), with that axis
/// kept as size 1. Broadcasts like burn's subtraction.
fn point_distances<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> Tensor<D> {
    (a - b)
        .square()
        .sum_dim(D - 1)
        .clamp_min(MIN_SQUARED_DISTANCE_M2)
        .sqrt()
}

/// `[1, P, 3]` -> `[P, 3]`, with a message naming the argument when the shape is wrong.
fn single_cloud(t: Tensor<3>, function: &str, name: &str) -> Tensor<2> {
    let [b, p, c] = t.dims();
    assert!(
        b == 1 && c == 3,
        "{function}: `{name}` must be [1, P, 3] (batch 1, metres), got [{b}, {p}, {c}]"
    );
    t.reshape([p, 3])
}
