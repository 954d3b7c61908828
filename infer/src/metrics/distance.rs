//! ADD and ADD-S (ADI): the average model-point distances between an estimated and a
//! ground-truth pose, as bop_toolkit's `pose_error.add` and `pose_error.adi` compute them.
//!
//! - ADD: the mean over model points `m` of `|(R_e m + t_e) - (R_g m + t_g)|`.
//! - ADD-S: the mean over model points of the distance from the gt-transformed point to the
//!   **nearest** est-transformed point (bop_toolkit builds a k-d tree on the estimated points
//!   and queries it with the ground-truth points; DenseFusion's training loss goes the other
//!   way, which is not the metric).
//!
//! The nearest-point search is exact (kiddo's k-d tree, exact queries). Because a rotation
//! keeps distances, the tree is built once per model in the model frame and each gt point is
//! moved into the estimate's model frame, `R_eᵀ (R_g m + t_g - t_e)`: the same distances as
//! bop_toolkit's, to rounding, without a tree per estimate.
//!
//! Everything is f64 and millimetres.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use scenes::glam::DVec3;
use scenes::{Mesh, Pose};

/// Below this many points a parallel split costs more than it saves.
const PARALLEL_MIN_POINTS: usize = 4096;

/// ADD in millimetres over `points_mm` (model frame, mm). NaN when there are no points, as
/// the mean of nothing is in numpy.
pub fn add(pose_est: &Pose, pose_gt: &Pose, points_mm: &[DVec3]) -> f64 {
    mean_over(points_mm, |m| {
        pose_est
            .transform_point(m)
            .distance(pose_gt.transform_point(m))
    })
}

/// ADD-S (bop_toolkit's `adi`) in millimetres over `points_mm`; see the module documentation.
/// Builds a k-d tree on every call: use [`ModelPoints::adi`] to evaluate many poses of one
/// model. NaN when there are no points.
pub fn adi(pose_est: &Pose, pose_gt: &Pose, points_mm: &[DVec3]) -> f64 {
    ModelPoints::new(points_mm.to_vec()).adi(pose_est, pose_gt)
}

/// A model's evaluation points (model frame, mm) with the k-d tree that ADD-S queries.
pub struct ModelPoints {
    points: Vec<DVec3>,
    /// `None` for an empty point set (kiddo cannot build an empty tree).
    tree: Option<ImmutableKdTree<f64, 3>>,
}

impl std::fmt::Debug for ModelPoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelPoints")
            .field("len", &self.points.len())
            .finish_non_exhaustive()
    }
}

impl ModelPoints {
    /// The points, in millimetres in the model frame.
    pub fn new(points_mm: Vec<DVec3>) -> ModelPoints {
        let coords: Vec<[f64; 3]> = points_mm.iter().map(|p| p.to_array()).collect();
        // Construction fails only for more than u32::MAX points or non-finite
        // coordinates; such a set has no meaningful nearest point, and the queries then
        // fall back to brute force.
        let tree = (!coords.is_empty())
            .then(|| ImmutableKdTree::new_from_slice(&coords).ok())
            .flatten();
        ModelPoints {
            points: points_mm,
            tree,
        }
    }

    /// Every vertex of `mesh` (positions in mm), as bop_toolkit evaluates with the
    /// `models_eval` meshes.
    pub fn from_mesh(mesh: &Mesh) -> ModelPoints {
        ModelPoints::new(mesh.positions.iter().map(|p| p.as_dvec3()).collect())
    }

    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// ADD in millimetres; see [`add`].
    pub fn add(&self, pose_est: &Pose, pose_gt: &Pose) -> f64 {
        add(pose_est, pose_gt, &self.points)
    }

    /// ADD-S in millimetres; see the module documentation.
    pub fn adi(&self, pose_est: &Pose, pose_gt: &Pose) -> f64 {
        // gt point -> the estimate's model frame, where the tree lives.
        let to_est_frame = pose_est.inverse().compose(pose_gt);
        match &self.tree {
            Some(tree) => mean_over(&self.points, |m| {
                let q = to_est_frame.transform_point(m).to_array();
                tree.query(&q)
                    .nearest_one::<SquaredEuclidean<f64>>()
                    .execute()
                    .distance
                    .sqrt()
            }),
            None => mean_over(&self.points, |m| {
                let q = to_est_frame.transform_point(m);
                self.points
                    .iter()
                    .map(|p| p.distance_squared(q))
                    .fold(f64::INFINITY, f64::min)
                    .sqrt()
            }),
        }
    }
}

/// The mean of `f` over `points`, in parallel for large sets (the sum is taken in a fixed
/// order of fixed-size chunks, so the result does not depend on thread timing).
fn mean_over(points: &[DVec3], f: impl Fn(DVec3) -> f64 + Sync) -> f64 {
    if points.is_empty() {
        return f64::NAN;
    }
    let sum_of = |chunk: &[DVec3]| chunk.iter().map(|&m| f(m)).sum::<f64>();
    let sum: f64 = if points.len() < PARALLEL_MIN_POINTS {
        sum_of(points)
    } else {
        let partial: Vec<f64> = points
            .par_chunks(PARALLEL_MIN_POINTS / 4)
            .map(sum_of)
            .collect();
        partial.iter().sum()
    };
    sum / points.len() as f64
}
