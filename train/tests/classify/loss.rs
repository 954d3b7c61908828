//! The label-smoothed cross-entropy against a hand computation.

use burn::prelude::*;
use pam_train::classify::loss::{smoothed_cross_entropy, smoothed_targets};

/// `log softmax(row)[k]`, in f64.
fn log_softmax(row: &[f64], k: usize) -> f64 {
    let sum: f64 = row.iter().map(|v| v.exp()).sum();
    row[k] - sum.ln()
}

#[test]
fn targets_spread_eps_over_the_other_classes() {
    let t = smoothed_targets(&[2, 0], 4, 0.2);
    let third = 0.2f32 / 3.0;
    assert_eq!(t, vec![third, third, 0.8, third, 0.8, third, third, third]);
}

#[test]
fn smoothed_and_plain_cross_entropy_match_a_hand_computation() {
    let device = Device::flex();
    let rows = [[1.0, 2.0, 3.0], [0.5, -1.0, 0.0]];
    let labels = [2usize, 0];
    let logits = Tensor::<2>::from_data(
        TensorData::new(
            rows.iter().flatten().map(|&v| v as f32).collect::<Vec<_>>(),
            [2, 3],
        ),
        &device,
    );
    // eps = 0: the mean of -log p(label).
    let plain = -(log_softmax(&rows[0], 2) + log_softmax(&rows[1], 0)) / 2.0;
    // eps = 0.2 over 3 classes: 0.8 on the label, 0.1 on each other class.
    let smooth_row = |row: &[f64], label: usize| {
        -(0..3)
            .map(|k| if k == label { 0.8 } else { 0.1 } * log_softmax(row, k))
            .sum::<f64>()
    };
    let smoothed = (smooth_row(&rows[0], 2) + smooth_row(&rows[1], 0)) / 2.0;
    for (eps, expected) in [(0.0, plain), (0.2, smoothed)] {
        let got = smoothed_cross_entropy(logits.clone(), &labels, eps).into_scalar::<f32>();
        assert!(
            (f64::from(got) - expected).abs() < 1e-5,
            "eps {eps}: {got} vs {expected}"
        );
    }
    // The first row by hand: log(e + e^2 + e^3) - 3 = 0.40761.
    assert!((-log_softmax(&rows[0], 2) - 0.407_606).abs() < 1e-5);
    assert!(
        smoothed > plain,
        "smoothing penalises confident right answers"
    );
}
