//! Loss values and side outputs against the f64 host reference (`reference.rs`), for both
//! losses and both symmetry modes, on and off the autodiff device.
//!
//! Tolerances: the crate computes in f32 at about 0.7 m from the camera, where one f32 ulp is
//! 6e-8 m; a few operations deep, 1e-6 m (1 µm) on points and distances is ~15 ulps.

use burn::prelude::*;

use crate::common::{
    RefinerSample, Sample, assert_close, f64s, flat, ints, run_estimator, run_refiner, values,
};

const W: f64 = 0.015;

fn check_estimator(seed: u64, symmetric: bool, device: &Device) {
    let sample = Sample::random(seed, 12, 20);
    let want = sample.expected(W, symmetric);
    let (got, _) = run_estimator(&sample, W, symmetric, device);
    let mode = if symmetric { "ADD-S" } else { "ADD" };
    assert_eq!(got.loss.dims(), [1]);
    assert_close(
        &format!("{mode} loss"),
        &f64s(&values(got.loss)),
        &[want.loss],
        1e-6,
        1e-5,
    );
    assert_eq!(
        ints(got.best),
        vec![want.best as i64],
        "{mode} best hypothesis"
    );
    assert_close(
        &format!("{mode} distance"),
        &f64s(&values(got.distance_m)),
        &[want.distances[want.best]],
        1e-6,
        0.0,
    );
    assert_eq!(got.new_points.dims(), [1, 12, 3]);
    assert_eq!(got.new_target.dims(), [1, 20, 3]);
    assert_close(
        &format!("{mode} new_points"),
        &f64s(&values(got.new_points)),
        &flat(&want.new_points),
        1e-6,
        0.0,
    );
    assert_close(
        &format!("{mode} new_target"),
        &f64s(&values(got.new_target)),
        &flat(&want.new_target),
        1e-6,
        0.0,
    );
}

#[test]
fn estimator_add_matches_the_host_reference() {
    check_estimator(1, false, &Device::flex());
    check_estimator(2, false, &Device::flex().autodiff());
}

#[test]
fn estimator_add_s_matches_the_host_reference() {
    check_estimator(3, true, &Device::flex());
    check_estimator(4, true, &Device::flex().autodiff());
}

#[test]
fn add_s_is_below_add_on_the_same_sample() {
    // ADD-S takes the nearest target, ADD a fixed one: per hypothesis, D_S <= D.
    let sample = Sample::random(5, 12, 20);
    let add = sample.expected(W, false).distances;
    let adds = sample.expected(W, true).distances;
    assert!(add.iter().zip(&adds).all(|(a, s)| s <= a));
    assert!(
        add.iter().zip(&adds).any(|(a, s)| s < &(a * 0.9)),
        "the sample exercises the matching"
    );
    let (plain, _) = run_estimator(&sample, W, false, &Device::flex());
    let (sym, _) = run_estimator(&sample, W, true, &Device::flex());
    assert!(values(sym.loss)[0] < values(plain.loss)[0]);
}

fn check_refiner(seed: u64, symmetric: bool, device: &Device) {
    let sample = RefinerSample::from_estimator(&Sample::random(seed, 12, 20), seed + 100);
    let want = sample.expected(symmetric);
    let (got, _, _) = run_refiner(&sample, symmetric, device);
    let mode = if symmetric {
        "refiner ADD-S"
    } else {
        "refiner ADD"
    };
    assert_eq!(got.loss.dims(), [1]);
    assert_close(
        &format!("{mode} loss"),
        &f64s(&values(got.loss)),
        &[want.loss],
        1e-6,
        1e-5,
    );
    assert_close(
        &format!("{mode} new_points"),
        &f64s(&values(got.new_points)),
        &flat(&want.new_points),
        1e-6,
        0.0,
    );
    assert_close(
        &format!("{mode} new_target"),
        &f64s(&values(got.new_target)),
        &flat(&want.new_target),
        1e-6,
        0.0,
    );
}

#[test]
fn refiner_add_matches_the_host_reference() {
    check_refiner(6, false, &Device::flex());
    check_refiner(7, false, &Device::flex().autodiff());
}

#[test]
fn refiner_add_s_matches_the_host_reference() {
    check_refiner(8, true, &Device::flex());
    check_refiner(9, true, &Device::flex().autodiff());
}

#[test]
fn best_is_the_first_of_equal_confidences() {
    let mut sample = Sample::random(10, 6, 8);
    sample.confidence = vec![0.3, 0.7, 0.2, 0.7, 0.7, 0.1];
    let (got, _) = run_estimator(&sample, W, false, &Device::flex());
    assert_eq!(ints(got.best), vec![1]);
}

#[test]
fn confidence_regulariser_enters_as_minus_w_log_c() {
    // Same sample, two weights: the difference is -(w2 - w1) mean(log c), by hand.
    let sample = Sample::random(12, 6, 8);
    let mean_log_c = sample
        .confidence
        .iter()
        .map(|&c| (c as f64).ln())
        .sum::<f64>()
        / 6.0;
    let (a, _) = run_estimator(&sample, 0.0, false, &Device::flex());
    let (b, _) = run_estimator(&sample, 0.1, false, &Device::flex());
    let diff = values(b.loss)[0] as f64 - values(a.loss)[0] as f64;
    assert!(
        (diff - (-0.1 * mean_log_c)).abs() < 1e-6,
        "{diff} vs {}",
        -0.1 * mean_log_c
    );
}
