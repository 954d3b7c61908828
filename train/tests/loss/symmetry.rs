//! A symmetric object seen in a symmetric pose: every hypothesis is right up to the symmetry,
//! so ADD-S is ~0 while ADD is the chord the symmetry turns each point by, and the gradient
//! at zero distance is finite.

use burn::prelude::*;

use crate::common::{RefinerSample, Sample, run_estimator, run_refiner, values};
use crate::reference;

const RADIUS_M: f64 = 0.05;

/// Two rings of 8 points (radius 5 cm, at z = ±3 cm): symmetric under 45° turns about z.
fn rings() -> Vec<reference::V3> {
    let mut points = Vec::new();
    for z in [-0.03, 0.03] {
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::TAU / 8.0;
            points.push([RADIUS_M * a.cos(), RADIUS_M * a.sin(), z]);
        }
    }
    points
}

/// A sample whose target is the rings turned by 90° about z then posed by (q_gt, t_gt), and
/// whose hypotheses all say (q_gt, t_gt), so each predicted point lands on another target.
fn symmetric_sample() -> Sample {
    let model = rings();
    let (m, n) = (model.len(), 5);
    let q_gt = [0.8, 0.2, -0.4, 0.3];
    let r_gt = reference::rotation(q_gt);
    let half = std::f64::consts::FRAC_PI_4; // half of 90°
    let turn = reference::rotation([half.cos(), 0.0, 0.0, half.sin()]);
    let t_gt = [0.02, 0.01, 0.6];
    let target: Vec<_> = model
        .iter()
        .map(|&p| reference::add(reference::apply(&r_gt, reference::apply(&turn, p)), t_gt))
        .collect();
    let points: Vec<reference::V3> = (0..n).map(|i| target[3 * i]).collect();
    let f = |v: Vec<f64>| v.into_iter().map(|x| x as f32).collect::<Vec<f32>>();
    Sample {
        n,
        m,
        rotation: f((0..n)
            .flat_map(|i| q_gt.map(|c| c * (1.0 + i as f64 * 0.25)))
            .collect()),
        translation: f(points
            .iter()
            .flat_map(|p| reference::sub(t_gt, *p))
            .collect()),
        confidence: vec![0.5, 0.6, 0.7, 0.8, 0.9],
        points: f(points.into_iter().flatten().collect()),
        model: f(model.into_iter().flatten().collect()),
        target: f(target.into_iter().flatten().collect()),
    }
}

#[test]
fn estimator_add_s_is_zero_where_add_is_the_chord() {
    let sample = symmetric_sample();
    // A 90° turn moves each point by the chord 2 r sin(45°).
    let chord = 2.0 * RADIUS_M * std::f64::consts::FRAC_PI_4.sin();
    let (add, _) = run_estimator(&sample, 0.015, false, &Device::flex());
    let add_m = values(add.distance_m)[0] as f64;
    assert!(
        (add_m - chord).abs() < 1e-6,
        "ADD {add_m} m, expected the chord {chord} m"
    );

    let ad = Device::flex().autodiff();
    let (adds, leaves) = run_estimator(&sample, 0.015, true, &ad);
    let adds_m = values(adds.distance_m.clone())[0] as f64;
    assert!(adds_m < 1e-6, "ADD-S {adds_m} m, expected ~0");
    let grads = adds.loss.backward();
    for (name, leaf) in [
        ("rotation", &leaves.rotation),
        ("translation", &leaves.translation),
    ] {
        let g = values(leaf.grad(&grads).unwrap());
        assert!(
            g.iter().all(|x| x.is_finite()),
            "{name} gradient at zero distance: {g:?}"
        );
    }
}

#[test]
fn refiner_add_s_is_zero_where_add_is_the_chord() {
    // The refiner's target is in the estimate's frame: the turned rings themselves, and the
    // refiner says "no correction".
    let model = rings();
    let half = std::f64::consts::FRAC_PI_4;
    let turn = reference::rotation([half.cos(), 0.0, 0.0, half.sin()]);
    let f = |v: Vec<f64>| v.into_iter().map(|x| x as f32).collect::<Vec<f32>>();
    let target = f(model
        .iter()
        .flat_map(|&p| reference::apply(&turn, p))
        .collect());
    let sample = RefinerSample {
        q: [2.0, 0.0, 0.0, 0.0],
        t: [0.0; 3],
        model: f(model.into_iter().flatten().collect()),
        points: target[..15].to_vec(),
        target,
    };
    let chord = 2.0 * RADIUS_M * half.sin();
    let (add, _, _) = run_refiner(&sample, false, &Device::flex());
    let add_m = values(add.loss)[0] as f64;
    assert!(
        (add_m - chord).abs() < 1e-6,
        "ADD {add_m} m, expected the chord {chord} m"
    );
    let ad = Device::flex().autodiff();
    let (adds, q, t) = run_refiner(&sample, true, &ad);
    let adds_m = values(adds.loss.clone())[0] as f64;
    assert!(adds_m < 1e-6, "ADD-S {adds_m} m, expected ~0");
    let grads = adds.loss.backward();
    for (name, leaf) in [("q", &q), ("t", &t)] {
        let g = values(leaf.grad(&grads).unwrap());
        assert!(
            g.iter().all(|x| x.is_finite()),
            "{name} gradient at zero distance: {g:?}"
        );
    }
}
