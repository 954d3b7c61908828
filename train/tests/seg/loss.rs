//! Cross-entropy against a hand computation, and its gradient against finite differences
//! and the closed form `(softmax - onehot) / pixels`.

use burn::prelude::*;
use pam_train::seg::loss::{cross_entropy, cross_entropy_sum};

/// `[1, 3, 2, 2]` logits whose softmax probabilities of the labels are 1/3, 2/4, 1/4, 1/5.
fn hand_case(device: &Device) -> (Tensor<4>, Tensor<3, Int>) {
    let (l2, l3) = (2f32.ln(), 3f32.ln());
    #[rustfmt::skip]
    let logits = vec![
        // class 0 at pixels (0,0) (0,1) (1,0) (1,1)
        0.0, 0.0, 0.0, l3,
        // class 1
        0.0, l2, 0.0, 0.0,
        // class 2
        0.0, 0.0, l2, 0.0,
    ];
    let logits = Tensor::from_data(TensorData::new(logits, [1, 3, 2, 2]), device);
    let labels = Tensor::from_data(TensorData::new(vec![0i64, 1, 0, 2], [1, 2, 2]), device);
    (logits, labels)
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
}

#[test]
fn cross_entropy_is_the_mean_negative_log_probability() {
    let device = Device::default();
    let (logits, labels) = hand_case(&device);
    // -ln(1/3) - ln(2/4) - ln(1/4) - ln(1/5) = ln(3 * 2 * 4 * 5) = ln 120.
    let sum = cross_entropy_sum(logits.clone(), labels.clone()).into_scalar::<f32>();
    assert!((f64::from(sum) - 120f64.ln()).abs() < 1e-5, "{sum}");
    let mean = cross_entropy(logits, labels).into_scalar::<f32>();
    assert!((f64::from(mean) - 120f64.ln() / 4.0).abs() < 1e-6, "{mean}");
}

#[test]
fn cross_entropy_is_large_for_confident_mistakes_and_small_for_confident_hits() {
    let device = Device::default();
    let logits = Tensor::<4>::from_data(
        TensorData::new(vec![10.0f32, 0.0, 0.0, 10.0], [1, 2, 1, 2]),
        &device,
    );
    let right = Tensor::from_data(TensorData::new(vec![0i64, 1], [1, 1, 2]), &device);
    let wrong = Tensor::from_data(TensorData::new(vec![1i64, 0], [1, 1, 2]), &device);
    // ln(1 + e^-10) and ln(1 + e^10).
    let hit = f64::from(cross_entropy(logits.clone(), right).into_scalar::<f32>());
    let miss = f64::from(cross_entropy(logits, wrong).into_scalar::<f32>());
    assert!((hit - (1.0 + (-10f64).exp()).ln()).abs() < 1e-6, "{hit}");
    assert!((miss - (1.0 + 10f64.exp()).ln()).abs() < 1e-4, "{miss}");
}

#[test]
fn gradient_matches_finite_differences_and_the_closed_form() {
    let device = Device::default().autodiff();
    let (logits, labels) = hand_case(&device);
    let x = logits.detach().require_grad();
    let grads = cross_entropy(x.clone(), labels.clone()).backward();
    let g = values(x.grad(&grads).expect("logits have a gradient"));

    let base = values(x.clone().detach());
    let eps = 1e-2f32;
    let loss_at = |data: Vec<f32>| -> f64 {
        let t = Tensor::<4>::from_data(TensorData::new(data, [1, 3, 2, 2]), &device);
        f64::from(cross_entropy(t, labels.clone()).into_scalar::<f32>())
    };
    for i in 0..base.len() {
        let mut up = base.clone();
        up[i] += eps;
        let mut down = base.clone();
        down[i] -= eps;
        let numeric = (loss_at(up) - loss_at(down)) / (2.0 * f64::from(eps));
        assert!(
            (numeric - f64::from(g[i])).abs() < 1e-3,
            "logit {i}: autodiff {} vs finite differences {numeric}",
            g[i]
        );
    }
    // Closed form at pixel (0,0): softmax (1/3, 1/3, 1/3), label 0, 4 pixels.
    let expected = [-2.0 / 12.0, 1.0 / 12.0, 1.0 / 12.0];
    for (c, e) in expected.iter().enumerate() {
        assert!(
            (f64::from(g[c * 4]) - e).abs() < 1e-6,
            "class {c}: {}",
            g[c * 4]
        );
    }
    // Pixel (1,1): logits (ln 3, 0, 0) -> softmax (3/5, 1/5, 1/5), label 2.
    let expected = [3.0 / 20.0, 1.0 / 20.0, -4.0 / 20.0];
    for (c, e) in expected.iter().enumerate() {
        assert!(
            (f64::from(g[c * 4 + 3]) - e).abs() < 1e-6,
            "class {c}: {}",
            g[c * 4 + 3]
        );
    }
}
