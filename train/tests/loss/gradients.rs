//! Autodiff gradients against central finite differences of the same loss (N = 4, M = 6),
//! for the rotation, translation and confidence outputs and the refiner's (q, t), in both
//! symmetry modes.
//!
//! Step and tolerance, for f32: h = 1e-3 (inputs are O(0.01..1)). The loss is ~0.05, so its
//! f32 rounding is ~1e-8 and the difference quotient's rounding error ~1e-8 / 2h = 5e-6, hence
//! the absolute 5e-5. The truncation error h²/6 |f'''| is relative to the gradient and grows
//! as 1/D² for a point-to-target distance D: below 1e-3 for the centimetre distances here
//! (it reached 3e-3 on a sample with millimetre ones), hence the relative 5e-3. The worst
//! element measured is at 0.06 of that tolerance. Each input group must also have a gradient
//! at least 20x the absolute tolerance, so that a zero, a missing factor or a wrong sign
//! fails.
//!
//! ADD-S is piecewise smooth (the nearest target can switch): the test first checks, on the
//! host reference, that every predicted point's nearest target is further ahead of its second
//! nearest than a step of h can move the point, so the difference quotient never crosses a
//! switch.

use burn::prelude::*;

use crate::common::{RefinerSample, Sample, run_estimator, run_refiner, values};
use crate::reference::{self, V3};

const H: f32 = 1e-3;
const ATOL: f64 = 5e-5;
const RTOL: f64 = 5e-3;
const W: f64 = 0.015;
/// Hypotheses with nearly any rotation (quaternion noise 2), seeded so that the nearest-target
/// margins are 3.1x (estimator) and 4.3x (refiner) what a step needs, with 18 of 24 and 5 of 6
/// predicted points matched to another target than their own.
const SEED: u64 = 94;

fn compare(what: &str, analytic: &[f32], numeric: &[f64]) {
    assert_eq!(analytic.len(), numeric.len());
    let largest = numeric.iter().fold(0.0f64, |a, g| a.max(g.abs()));
    assert!(
        largest > 20.0 * ATOL,
        "{what}: gradient {largest} too small to test"
    );
    for (k, (&a, &f)) in analytic.iter().zip(numeric).enumerate() {
        let a = a as f64;
        assert!(
            (a - f).abs() <= ATOL + RTOL * f.abs(),
            "{what}[{k}]: autodiff {a}, finite difference {f}"
        );
    }
}

/// Central differences of `loss` over each element of `input`.
fn central(input: &[f32], loss: impl Fn(&[f32]) -> f32) -> Vec<f64> {
    (0..input.len())
        .map(|k| {
            let mut plus = input.to_vec();
            let mut minus = input.to_vec();
            plus[k] += H;
            minus[k] -= H;
            (loss(&plus) as f64 - loss(&minus) as f64) / (2.0 * H as f64)
        })
        .collect()
}

/// Central differences of `value` over the sample's rotation, translation and confidence
/// outputs.
fn output_differences(sample: &Sample, value: impl Fn(&Sample) -> f32) -> [Vec<f64>; 3] {
    let over = |field: &[f32], with: &dyn Fn(Vec<f32>) -> Sample| {
        central(field, |v| value(&with(v.to_vec())))
    };
    [
        over(&sample.rotation, &|rotation| Sample {
            rotation,
            ..sample.clone()
        }),
        over(&sample.translation, &|translation| Sample {
            translation,
            ..sample.clone()
        }),
        over(&sample.confidence, &|confidence| Sample {
            confidence,
            ..sample.clone()
        }),
    ]
}

/// How far one step moves a predicted point `R(q̂) m + t`: by h for a step in t, and by at most
/// 2 |m| h / |q| for a step in one component of q (`q m q̄` changes by `δ m q̄ + q m δ̄`, and
/// the normalisation divides by |q|). Distances to targets change by no more, so the nearest
/// target cannot switch where its lead over the second is twice that.
fn step_displacement(qs: &[[f64; 4]], model: &[V3]) -> f64 {
    let q_min = qs
        .iter()
        .map(|q| q.iter().map(|c| c * c).sum::<f64>().sqrt())
        .fold(f64::INFINITY, f64::min);
    let m_max = model
        .iter()
        .map(|m| reference::dist(*m, [0.0; 3]))
        .fold(0.0, f64::max);
    2.0 * H as f64 * (2.0 * m_max / q_min).max(1.0)
}

/// The smallest margin between nearest and second-nearest target over all predictions, and
/// how many predictions have a nearest target other than their own (where ADD-S differs
/// from ADD).
fn nearest_margin(poses: &[(reference::M3, V3)], model: &[V3], target: &[V3]) -> (f64, usize) {
    let mut margin = f64::INFINITY;
    let mut switched = 0;
    for (r, t) in poses {
        for (j, &m) in model.iter().enumerate() {
            let x = reference::add(reference::apply(r, m), *t);
            let d = reference::sorted_distances(x, target);
            margin = margin.min(d[1] - d[0]);
            switched += usize::from(reference::dist(x, target[j]) > d[0]);
        }
    }
    (margin, switched)
}

/// Fails unless the matching cannot switch within a step and ADD-S differs from ADD.
fn check_setup(poses: &[(reference::M3, V3)], qs: &[[f64; 4]], model: &[V3], target: &[V3]) {
    let (margin, switched) = nearest_margin(poses, model, target);
    let step = step_displacement(qs, model);
    assert!(
        margin > step,
        "test setup: nearest margin {margin} m <= step {step} m"
    );
    assert!(
        switched * 4 >= poses.len() * model.len(),
        "test setup: only {switched} points match another target"
    );
}

fn check_estimator(symmetric: bool) {
    let sample = Sample::with_rotation_noise(SEED, 4, 6, 2.0);
    let mode = if symmetric { "ADD-S" } else { "ADD" };
    if symmetric {
        let qs = sample.host_rotations();
        let points = crate::common::rows(&sample.points);
        let translations = crate::common::rows(&sample.translation);
        let poses: Vec<_> = (0..4)
            .map(|i| {
                (
                    reference::rotation(qs[i]),
                    reference::add(points[i], translations[i]),
                )
            })
            .collect();
        let model = crate::common::rows(&sample.model);
        check_setup(&poses, &qs, &model, &crate::common::rows(&sample.target));
    }

    let ad = Device::flex().autodiff();
    let (loss, leaves) = run_estimator(&sample, W, symmetric, &ad);
    let grads = loss.loss.backward();
    let grad = |t: &Tensor<3>| values(t.grad(&grads).expect("a gradient for every output"));
    let (g_r, g_t, g_c) = (
        grad(&leaves.rotation),
        grad(&leaves.translation),
        grad(&leaves.confidence),
    );

    let plain = Device::flex();
    let value = |s: &Sample| values(run_estimator(s, W, symmetric, &plain).0.loss)[0];
    let [fd_r, fd_t, fd_c] = output_differences(&sample, value);
    compare(&format!("{mode} d/d rotation"), &g_r, &fd_r);
    compare(&format!("{mode} d/d translation"), &g_t, &fd_t);
    compare(&format!("{mode} d/d confidence"), &g_c, &fd_c);
}

#[test]
fn estimator_add_gradients_match_finite_differences() {
    check_estimator(false);
}

#[test]
fn estimator_add_s_gradients_match_finite_differences() {
    check_estimator(true);
}

fn check_refiner(symmetric: bool) {
    let sample =
        RefinerSample::from_estimator(&Sample::with_rotation_noise(SEED, 4, 6, 2.0), SEED + 1);
    let mode = if symmetric {
        "refiner ADD-S"
    } else {
        "refiner ADD"
    };
    if symmetric {
        let q = sample.q.map(|c| c as f64);
        let model = crate::common::rows(&sample.model);
        let pose = (reference::rotation(q), sample.t.map(|c| c as f64));
        check_setup(&[pose], &[q], &model, &crate::common::rows(&sample.target));
    }
    let ad = Device::flex().autodiff();
    let (loss, q, t) = run_refiner(&sample, symmetric, &ad);
    let grads = loss.loss.backward();
    let g_q = values(q.grad(&grads).expect("a gradient for q"));
    let g_t = values(t.grad(&grads).expect("a gradient for t"));

    let plain = Device::flex();
    let value = |s: &RefinerSample| values(run_refiner(s, symmetric, &plain).0.loss)[0];
    let fd_q = central(&sample.q, |v| {
        value(&RefinerSample {
            q: v.try_into().unwrap(),
            ..sample.clone()
        })
    });
    let fd_t = central(&sample.t, |v| {
        value(&RefinerSample {
            t: v.try_into().unwrap(),
            ..sample.clone()
        })
    });
    compare(&format!("{mode} d/dq"), &g_q, &fd_q);
    compare(&format!("{mode} d/dt"), &g_t, &fd_t);
}

#[test]
fn refiner_add_gradients_match_finite_differences() {
    check_refiner(false);
}

#[test]
fn refiner_add_s_gradients_match_finite_differences() {
    check_refiner(true);
}

#[test]
fn centroid_term_gradients_match_finite_differences() {
    let sample = Sample::with_rotation_noise(SEED, 4, 6, 2.0);
    let (loss, leaves) = run_estimator(&sample, W, false, &Device::flex().autodiff());
    let grads = loss.centroid_m.backward();
    let g_r = values(leaves.rotation.grad(&grads).expect("a rotation gradient"));
    let g_t = values(
        leaves
            .translation
            .grad(&grads)
            .expect("a translation gradient"),
    );
    let value = |s: &Sample| values(run_estimator(s, W, false, &Device::flex()).0.centroid_m)[0];
    let [fd_r, fd_t, _] = output_differences(&sample, value);
    compare("centroid d/d rotation", &g_r, &fd_r);
    compare("centroid d/d translation", &g_t, &fd_t);
}
