//! Nearest-target matching for the ADD-S losses: for every predicted point, the index of the
//! closest target point (k = 1, DenseFusion's `knn` direction: predictions query the targets).
//!
//! Why on the host with a k-d tree: the estimator's ADD-S has N·M queries (1000 hypotheses x 2600
//! model points = 2.6 M for YCB) against M targets. A device-side pairwise-distance argmin needs
//! N·M·M distances (6.8 G for YCB) even when chunked, while an exact k-d tree answers each query in
//! about log M steps and needs memory only for the queries (the predictions read back once, 12
//! bytes per point) and the indices. The indices are constants in the loss (no gradient flows
//! through the matching, as in DenseFusion's Pytorch-1.0 branch), so nothing is lost by leaving the
//! device: the matched targets are gathered back there and the distances computed on the device,
//! with the gradient through the predictions.
//!
//! The tree is kiddo's exact `ImmutableKdTree` in f32 (the predictions' precision), queried in
//! fixed-size chunks in parallel with rayon (one kiddo batch query per chunk: kiddo's results
//! are those of single queries, by position). Every query is independent and written to its
//! own slot, so the result does not depend on the thread count or the scheduling. Between targets
//! at exactly the same distance the tree picks one deterministically, not necessarily the
//! lowest index.
//!
//! `pam_infer::metrics::ModelPoints` holds a k-d tree too, but in f64 millimetres and only
//! for mean distances (no indices), so it cannot serve here.

use burn::prelude::*;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

/// Queries per rayon task: large enough that scheduling costs nothing next to the queries.
const CHUNK: usize = 4096;

/// For each query point, the index into `targets` of its nearest target (Euclidean, exact).
/// Panics when `targets` is empty (nothing to match against is a caller error).
pub fn nearest_indices(queries: &[[f32; 3]], targets: &[[f32; 3]]) -> Vec<u32> {
    assert!(
        !targets.is_empty(),
        "nearest_indices: no target points to match {} queries against",
        queries.len()
    );
    // kiddo's only construction error for an immutable tree is an item index overflow (more
    // than u32::MAX targets).
    let tree = ImmutableKdTree::<f32, 3>::new_from_slice(targets)
        .expect("fewer than u32::MAX target points");
    let mut out = vec![0u32; queries.len()];
    out.par_chunks_mut(CHUNK)
        .zip(queries.par_chunks(CHUNK))
        .for_each(|(slots, chunk)| {
            let found = tree
                .query_batch(chunk)
                .nearest_one::<SquaredEuclidean<f32>>()
                .execute();
            for (slot, r) in slots.iter_mut().zip(found.iter()) {
                *slot = r.item;
            }
        });
    out
}

/// `predictions [Q, 3]` -> `[Q, 3]`: for each prediction the nearest row of `targets [M, 3]`,
/// as a constant (both inputs are read detached; the result carries no gradient).
pub fn matched_targets(predictions: Tensor<2>, targets: Tensor<2>) -> Tensor<2> {
    let device = targets.device();
    let queries = host_points(predictions.detach());
    let target_points = host_points(targets.clone().detach());
    let indices: Vec<i32> = nearest_indices(&queries, &target_points)
        .into_iter()
        .map(|i| i as i32)
        .collect();
    let n = indices.len();
    let indices = Tensor::<1, Int>::from_data(TensorData::new(indices, [n]), &device);
    targets.detach().select(0, indices)
}

/// A `[P, 3]` tensor's rows on the host.
fn host_points(points: Tensor<2>) -> Vec<[f32; 3]> {
    let flat = points
        .into_data()
        .try_into_vec_as::<f32>()
        .expect("float points convert to f32");
    let (rows, rest) = flat.as_chunks::<3>();
    debug_assert!(rest.is_empty());
    rows.to_vec()
}
