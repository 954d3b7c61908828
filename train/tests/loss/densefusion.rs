//! Against DenseFusion's own formulas run in PyTorch (float64, autograd):
//! `fixtures/densefusion_loss.json`, written by `fixtures/make_densefusion_loss.py` from
//! loss.py / loss_refiner.py. Values and gradients, ADD and ADD-S, estimator and refiner.
//!
//! The fixture's inputs are f32-representable, so the only difference is the crate's f32
//! arithmetic: 1e-6 m on points and distances (see values.rs), and 1e-5 + 1e-3 relative on
//! gradients (a few hundred f32 operations each).

use std::path::Path;

use burn::prelude::*;
use serde_json::Value;

use crate::common::{
    RefinerSample, Sample, assert_close, f64s, ints, run_estimator, run_refiner, values,
};

fn fixture() -> Value {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/loss/fixtures/densefusion_loss.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn floats(v: &Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("fixture: `{key}` is not an array"))
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn f32s(v: &Value, key: &str) -> Vec<f32> {
    floats(v, key).into_iter().map(|x| x as f32).collect()
}

fn number(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("fixture: `{key}` is not a number"))
}

#[test]
fn matches_pytorch_densefusion() {
    let fixture = fixture();
    let cases = fixture["cases"].as_array().expect("cases");
    assert!(cases.len() >= 2, "an ADD and an ADD-S case");
    for case in cases {
        let symmetric = case["symmetric"].as_bool().unwrap();
        let mode = if symmetric { "ADD-S" } else { "ADD" };
        let (n, m) = (number(case, "n") as usize, number(case, "m") as usize);
        let sample = Sample {
            n,
            m,
            rotation: f32s(case, "rotation"),
            translation: f32s(case, "translation"),
            confidence: f32s(case, "confidence"),
            points: f32s(case, "points"),
            model: f32s(case, "model_points"),
            target: f32s(case, "target"),
        };
        let want = &case["estimator"];
        let (got, leaves) = run_estimator(
            &sample,
            number(case, "w"),
            symmetric,
            &Device::flex().autodiff(),
        );
        assert_eq!(
            ints(got.best.clone()),
            vec![number(want, "best") as i64],
            "{mode} best"
        );
        let close = |what: &str, got: Vec<f32>, key: &str, atol: f64, rtol: f64| {
            let want = match &want[key] {
                Value::Number(x) => vec![x.as_f64().unwrap()],
                _ => floats(want, key),
            };
            assert_close(
                &format!("{mode} estimator {what}"),
                &f64s(&got),
                &want,
                atol,
                rtol,
            );
        };
        close("loss", values(got.loss.clone()), "loss", 1e-6, 1e-5);
        close(
            "distance",
            values(got.distance_m.clone()),
            "distance_m",
            1e-6,
            0.0,
        );
        close(
            "new_points",
            values(got.new_points.clone()),
            "new_points",
            1e-6,
            0.0,
        );
        close(
            "new_target",
            values(got.new_target.clone()),
            "new_target",
            1e-6,
            0.0,
        );
        let grads = got.loss.backward();
        close(
            "d/d rotation",
            values(leaves.rotation.grad(&grads).unwrap()),
            "grad_rotation",
            1e-5,
            1e-3,
        );
        close(
            "d/d translation",
            values(leaves.translation.grad(&grads).unwrap()),
            "grad_translation",
            1e-5,
            1e-3,
        );
        close(
            "d/d confidence",
            values(leaves.confidence.grad(&grads).unwrap()),
            "grad_confidence",
            1e-5,
            1e-3,
        );

        let want = &case["refiner"];
        let q = f32s(want, "q");
        let t = f32s(want, "t");
        let sample = RefinerSample {
            q: [q[0], q[1], q[2], q[3]],
            t: [t[0], t[1], t[2]],
            model: f32s(case, "model_points"),
            target: f32s(want, "target"),
            points: f32s(want, "points"),
        };
        let (got, q, t) = run_refiner(&sample, symmetric, &Device::flex().autodiff());
        let close = |what: &str, got: Vec<f32>, key: &str, atol: f64, rtol: f64| {
            let want = match &want[key] {
                Value::Number(x) => vec![x.as_f64().unwrap()],
                _ => floats(want, key),
            };
            assert_close(
                &format!("{mode} refiner {what}"),
                &f64s(&got),
                &want,
                atol,
                rtol,
            );
        };
        close("loss", values(got.loss.clone()), "loss", 1e-6, 1e-5);
        close(
            "new_points",
            values(got.new_points.clone()),
            "new_points",
            1e-6,
            0.0,
        );
        close(
            "new_target",
            values(got.new_target.clone()),
            "new_target",
            1e-6,
            0.0,
        );
        let grads = got.loss.backward();
        close(
            "d/dq",
            values(q.grad(&grads).unwrap()),
            "grad_q",
            1e-5,
            1e-3,
        );
        close(
            "d/dt",
            values(t.grad(&grads).unwrap()),
            "grad_t",
            1e-5,
            1e-3,
        );
    }
}
