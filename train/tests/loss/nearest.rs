//! The nearest-target matching: exact against brute force in f64, independent of the thread
//! count, and correct with many duplicate targets.

use pam_train::loss::nearest::nearest_indices;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_points(seed: u64, count: usize, half_width: f32) -> Vec<[f32; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| [0; 3].map(|_| rng.random_range(-half_width..half_width)))
        .collect()
}

fn d2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    (0..3).map(|k| (a[k] as f64 - b[k] as f64).powi(2)).sum()
}

/// Every index is a nearest target: its squared distance equals the brute-force minimum
/// (to f32 rounding of the tree's own distance, 1e-6 relative).
fn assert_nearest(queries: &[[f32; 3]], targets: &[[f32; 3]], got: &[u32]) {
    assert_eq!(got.len(), queries.len());
    for (k, (q, &i)) in queries.iter().zip(got).enumerate() {
        let best = targets
            .iter()
            .map(|t| d2(q, t))
            .fold(f64::INFINITY, f64::min);
        let chosen = d2(q, &targets[i as usize]);
        assert!(
            chosen <= best * (1.0 + 1e-6) + 1e-18,
            "query {k}: index {i} at {chosen}, nearest at {best}"
        );
    }
}

#[test]
fn matches_brute_force_across_chunks() {
    // More queries than one parallel chunk (4096), targets like a 12 cm model.
    let targets = random_points(31, 300, 0.06);
    let queries = random_points(32, 10_000, 0.08);
    let got = nearest_indices(&queries, &targets);
    assert_nearest(&queries, &targets, &got);
    // With random f32 points ties do not happen: the indices are the brute-force ones.
    let first_min = |q: &[f32; 3]| {
        (0..targets.len())
            .min_by(|&a, &b| d2(q, &targets[a]).total_cmp(&d2(q, &targets[b])))
            .unwrap() as u32
    };
    let differing = queries
        .iter()
        .zip(&got)
        .filter(|(q, i)| first_min(q) != **i)
        .count();
    assert_eq!(differing, 0);
}

#[test]
fn independent_of_the_thread_count() {
    let targets = random_points(33, 500, 0.06);
    let queries = random_points(34, 20_000, 0.08);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| nearest_indices(&queries, &targets))
    };
    let one = run(1);
    assert_eq!(one, run(3));
    assert_eq!(one, run(8));
}

#[test]
fn duplicate_targets_still_match() {
    // 100 copies of one point plus two others: any copy is a right answer.
    let mut targets = vec![[0.01f32, 0.02, 0.03]; 100];
    targets.push([0.5, 0.5, 0.5]);
    targets.push([-0.5, 0.0, 0.0]);
    let queries = random_points(35, 200, 0.6);
    let got = nearest_indices(&queries, &targets);
    assert_nearest(&queries, &targets, &got);
}

#[test]
#[should_panic(expected = "no target points")]
fn no_targets_is_an_error() {
    nearest_indices(&[[0.0; 3]], &[]);
}

#[test]
fn non_finite_predictions_do_not_panic() {
    // A diverged network: the matching must still return valid indices (the loss is NaN or
    // infinite anyway and the caller sees that), not abort the run.
    let targets = random_points(36, 50, 0.06);
    let queries = vec![
        [f32::NAN, 0.0, 0.0],
        [f32::INFINITY, 0.0, 0.0],
        [0.0, f32::NEG_INFINITY, f32::NAN],
    ];
    let got = nearest_indices(&queries, &targets);
    assert_eq!(got.len(), 3);
    assert!(got.iter().all(|&i| (i as usize) < targets.len()), "{got:?}");
}
