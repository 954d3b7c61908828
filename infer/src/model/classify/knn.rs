//! DGCNN's dynamic graph: the k nearest neighbours of every point in feature space, and the
//! gather of neighbour features along it.
//!
//! As in WangYueFt/dgcnn `knn()`, the ranking key is the negative squared distance
//! `2 x_i.x_j - |x_i|^2 - |x_j|^2` from one batched matmul, and the point itself (distance 0) is
//! its own nearest neighbour. The indices carry no gradient (they come from detached features);
//! the gradient flows through the gathered values.
//!
//! Features here are channels-last, `[B, N, C]`: the gather picks rows, and the EdgeConv matmul
//! runs over the last axis.

use burn::prelude::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Where the top-k of the distance rows runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KnnMethod {
    /// burn's `argtopk` on the device: on flex a full sort of every row, ~3x slower than
    /// [`KnnMethod::Host`] (210 vs 65 ms for B = 4, N = 1024, C = 64, k = 20, see `topk_time`).
    /// For the GPU backends, where the readback would cost more.
    Device,
    /// The distance matrix is read back and each row partially selected on the host (rayon).
    #[default]
    Host,
}

/// `-|x_i - x_j|^2` for all pairs: `x [B, N, C]` -> `[B, N, N]`.
pub fn neg_sq_distances(x: Tensor<3>) -> Tensor<3> {
    let inner = x.clone().matmul(x.clone().swap_dims(1, 2));
    let sq = x.square().sum_dim(2);
    inner.mul_scalar(2.0) - sq.clone() - sq.swap_dims(1, 2)
}

/// The `k` nearest neighbours of every point of `x [B, N, C]` in feature space, nearest first,
/// each point first in its own list (unless another point coincides with it): `[B, N, k]`
/// indices into the N points. Panics unless `1 <= k <= N`.
pub fn knn(x: Tensor<3>, k: usize, method: KnnMethod) -> Tensor<3, Int> {
    let [_, n, _] = x.dims();
    assert!(
        (1..=n).contains(&k),
        "kNN needs 1 <= k <= N points, got k = {k}, N = {n}"
    );
    let keys = neg_sq_distances(x.detach());
    match method {
        KnnMethod::Device => keys.argtopk(k, 2),
        KnnMethod::Host => host_topk(keys, k),
    }
}

/// The indices of the `k` largest keys of every row of `keys [B, N, N]`, largest first.
fn host_topk(keys: Tensor<3>, k: usize) -> Tensor<3, Int> {
    let [b, n, m] = keys.dims();
    let device = keys.device();
    let keys = keys
        .into_data()
        .try_into_vec_as::<f32>()
        .expect("float distances convert to f32");
    let mut out = vec![0i32; b * n * k];
    out.par_chunks_mut(k)
        .zip(keys.par_chunks(m))
        .for_each(|(slots, row)| {
            let mut order: Vec<u32> = (0..m as u32).collect();
            let larger = |a: &u32, c: &u32| row[*c as usize].total_cmp(&row[*a as usize]);
            if k < m {
                order.select_nth_unstable_by(k - 1, larger);
            }
            let top = &mut order[..k];
            top.sort_unstable_by(larger);
            for (slot, &j) in slots.iter_mut().zip(top.iter()) {
                *slot = j as i32;
            }
        });
    Tensor::<3, Int>::from_data(TensorData::new(out, [b, n, k]), &device)
}

/// The rows `x[b, idx[b, i, j], :]`: `x [B, N, C]`, `idx [B, N, k]` -> `[B, N, k, C]`.
///
/// One `select` on the flattened `[B * N, C]` rows with per-batch offsets: `select`'s backward
/// accumulates repeated indices (a point is the neighbour of many), as
/// `gather_backward_accumulates_repeated_neighbours` checks.
pub fn gather_neighbours(x: Tensor<3>, idx: Tensor<3, Int>) -> Tensor<4> {
    let [b, n, c] = x.dims();
    let [_, _, k] = idx.dims();
    let device = x.device();
    let offsets = Tensor::<1, Int>::arange(0..b as i64, &device)
        .mul_scalar(n as i64)
        .reshape([b, 1, 1]);
    let flat = (idx + offsets).reshape([b * n * k]);
    x.reshape([b * n, c]).select(0, flat).reshape([b, n, k, c])
}

/// DGCNN's edge features `concat(x_j - x_i, x_i)` for the neighbours `j` of each point `i`:
/// `x [B, N, C]`, `idx [B, N, k]` -> `[B, N, k, 2C]`.
pub fn edge_features(x: Tensor<3>, idx: Tensor<3, Int>) -> Tensor<4> {
    let [b, n, c] = x.dims();
    let [_, _, k] = idx.dims();
    let neighbours = gather_neighbours(x.clone(), idx);
    let centre = x.reshape([b, n, 1, c]).expand([b, n, k, c]);
    Tensor::cat(vec![neighbours - centre.clone(), centre], 3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random cloud `[B][N][C]` on the host.
    fn cloud(b: usize, n: usize, c: usize, seed: u64) -> Vec<Vec<Vec<f32>>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..b)
            .map(|_| {
                (0..n)
                    .map(|_| (0..c).map(|_| rng.random_range(-1.0f32..1.0)).collect())
                    .collect()
            })
            .collect()
    }

    fn to_tensor(cloud: &[Vec<Vec<f32>>], device: &Device) -> Tensor<3> {
        let (b, n, c) = (cloud.len(), cloud[0].len(), cloud[0][0].len());
        let flat: Vec<f32> = cloud.iter().flatten().flatten().copied().collect();
        Tensor::from_data(TensorData::new(flat, [b, n, c]), device)
    }

    fn host_ints(t: Tensor<3, Int>) -> Vec<i64> {
        t.into_data().iter::<i64>().collect()
    }

    #[test]
    fn knn_matches_a_brute_force_search_with_the_point_first() {
        let (b, n, c, k) = (2, 64, 5, 4);
        let points = cloud(b, n, c, 11);
        let device = Device::flex();
        let x = to_tensor(&points, &device);
        for method in [KnnMethod::Device, KnnMethod::Host] {
            let found = host_ints(knn(x.clone(), k, method));
            for (bi, batch) in points.iter().enumerate() {
                for (i, p) in batch.iter().enumerate() {
                    let mut d: Vec<(f32, usize)> = batch
                        .iter()
                        .enumerate()
                        .map(|(j, q)| (p.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum(), j))
                        .collect();
                    d.sort_by(|a, b| a.0.total_cmp(&b.0));
                    // No near-ties around the cut or inside the list, so rounding in the matmul
                    // form cannot reorder them: the test compares exact lists.
                    for w in d[..=k].windows(2) {
                        assert!(
                            w[1].0 - w[0].0 > 1e-4,
                            "near tie in the test cloud at {bi},{i}"
                        );
                    }
                    let expected: Vec<i64> = d[..k].iter().map(|&(_, j)| j as i64).collect();
                    let row = &found[(bi * n + i) * k..(bi * n + i + 1) * k];
                    assert_eq!(row, expected.as_slice(), "{method:?} batch {bi} point {i}");
                    assert_eq!(row[0], i as i64, "the point is its own nearest neighbour");
                }
            }
        }
    }

    #[test]
    fn edge_features_are_neighbour_minus_centre_then_centre() {
        let device = Device::flex();
        // Two batches of three 2-channel points; the second batch checks the offsets.
        let x = Tensor::<3>::from_data(
            [
                [[0.0, 1.0], [10.0, 20.0], [100.0, 200.0]],
                [[1.0, 1.0], [2.0, 2.0], [3.0, 5.0]],
            ],
            &device,
        );
        let idx = Tensor::<3, Int>::from_data(
            [[[0, 2], [1, 0], [2, 2]], [[0, 1], [1, 2], [2, 0]]],
            &device,
        );
        let e = edge_features(x, idx);
        assert_eq!(e.dims(), [2, 3, 2, 4]);
        let expected = TensorData::from([
            [
                [[0.0f32, 0.0, 0.0, 1.0], [100.0, 199.0, 0.0, 1.0]],
                [[0.0, 0.0, 10.0, 20.0], [-10.0, -19.0, 10.0, 20.0]],
                [[0.0, 0.0, 100.0, 200.0], [0.0, 0.0, 100.0, 200.0]],
            ],
            [
                [[0.0, 0.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]],
                [[0.0, 0.0, 2.0, 2.0], [1.0, 3.0, 2.0, 2.0]],
                [[0.0, 0.0, 3.0, 5.0], [-2.0, -4.0, 3.0, 5.0]],
            ],
        ]);
        e.into_data().assert_eq(&expected, false);
    }

    #[test]
    fn gather_backward_accumulates_repeated_neighbours() {
        let device = Device::flex().autodiff();
        let x = Tensor::<3>::ones([1, 3, 2], &device).require_grad();
        // Point 2 is picked four times, point 0 twice, point 1 never.
        let idx = Tensor::<3, Int>::from_data([[[2, 2], [2, 0], [0, 2]]], &device);
        let grads = gather_neighbours(x.clone(), idx).sum().backward();
        let g = x.grad(&grads).expect("x has a gradient");
        g.into_data().assert_eq(
            &TensorData::from([[[2.0f32, 2.0], [0.0, 0.0], [4.0, 4.0]]]),
            false,
        );
    }

    /// Device vs host top-k on a ModelNet-sized layer (B = 4, N = 1024, C = 64, k = 20), in the
    /// build profile that runs it:
    /// `cargo test -p pam-infer --lib classify::knn::tests::topk_time -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing, prints only"]
    fn topk_time() {
        let device = Device::flex();
        let _rng = crate::device_rng::seeded(&device, 12);
        let x = Tensor::<3>::random([4, 1024, 64], burn::tensor::Distribution::Default, &device);
        for method in [
            KnnMethod::Device,
            KnnMethod::Host,
            KnnMethod::Device,
            KnnMethod::Host,
        ] {
            let start = std::time::Instant::now();
            let idx = knn(x.clone(), 20, method).into_data();
            println!("{method:?}: {:.0} ms", start.elapsed().as_secs_f64() * 1e3);
            drop(idx);
        }
    }
}
