//! DenseFusion checkpoints load into the base configuration and compute what DenseFusion
//! computes: PoseNet's outputs on fixed inputs and the poses of its LineMod evaluation procedure
//! (estimator + refinement iterations), against the reference outputs saved by PyTorch.
//!
//! The case folder is `$PAM_DENSEFUSION_FIXTURE`, or `shared/fixtures/densefusion-linemod`.
//! The backend is `$PAM_TEST_BACKEND` (`flex` by default; `wgpu` in a `--features wgpu`
//! build), so the same case checks every backend against the same reference.

use std::path::{Path, PathBuf};

use burn::prelude::*;
use pam_infer::model::{PoseNetConfig, PoseRefineNetConfig};
use pam_infer::poses::{best_hypotheses, refine};
use pam_infer::weights::densefusion::{load_estimator, load_refiner};
use pam_infer::weights::named::collect;
use safetensors::SafeTensors;

use crate::common;
use crate::max_abs_diff;

/// The device `$PAM_TEST_BACKEND` names (`flex` when unset), printed so that the log says
/// which backend the case ran on.
fn test_device() -> Device {
    let name = std::env::var("PAM_TEST_BACKEND").unwrap_or_else(|_| "flex".into());
    let device = pam_infer::backend::device(Some(&name))
        .unwrap_or_else(|e| panic!("PAM_TEST_BACKEND={name}: {e}"));
    eprintln!("DenseFusion fixture on backend {name}: {device:?}");
    device
}

#[derive(serde::Deserialize)]
struct Case {
    num_points: usize,
    num_obj: usize,
    obj_index: i64,
    refine_iterations: usize,
    crop_hw: [usize; 2],
}

struct Expected {
    bytes: Vec<u8>,
}

impl Expected {
    fn f32(&self, name: &str) -> (Vec<usize>, Vec<f32>) {
        let st = SafeTensors::deserialize(&self.bytes).unwrap();
        let t = st
            .tensor(name)
            .unwrap_or_else(|_| panic!("{name} in expected.safetensors"));
        let data = t
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()));
        (t.shape().to_vec(), data.collect())
    }
    fn f64(&self, name: &str) -> Vec<f64> {
        let st = SafeTensors::deserialize(&self.bytes).unwrap();
        let t = st.tensor(name).unwrap();
        t.data()
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    fn i64(&self, name: &str) -> Vec<i64> {
        let st = SafeTensors::deserialize(&self.bytes).unwrap();
        let t = st.tensor(name).unwrap();
        t.data()
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
}

fn to_vec(t: Tensor<3>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap()
}

/// Quaternions q and -q are one rotation.
fn pose_row_diff(got: [f64; 7], want: &[f64]) -> f64 {
    let q_plus = (0..4).map(|i| (got[i] - want[i]).abs()).fold(0.0, f64::max);
    let q_minus = (0..4).map(|i| (got[i] + want[i]).abs()).fold(0.0, f64::max);
    let t = (4..7).map(|i| (got[i] - want[i]).abs()).fold(0.0, f64::max);
    q_plus.min(q_minus).max(t)
}

/// `$PAM_DENSEFUSION_FIXTURE`, else the shared fixture (a skip when missing, outside CI).
fn fixture_dir() -> Option<PathBuf> {
    match std::env::var_os("PAM_DENSEFUSION_FIXTURE") {
        Some(dir) => Some(PathBuf::from(dir)),
        None => common::shared("fixtures/densefusion-linemod"),
    }
}

fn read_case(dir: &Path) -> (Case, Expected) {
    let case: Case = serde_json::from_str(&std::fs::read_to_string(dir.join("case.json")).unwrap())
        .expect("case.json: num_points, num_obj, obj_index, refine_iterations, crop_hw");
    let bytes = std::fs::read(dir.join("expected.safetensors")).unwrap();
    (case, Expected { bytes })
}

#[test]
fn densefusion_checkpoints_reproduce_the_reference_outputs_and_poses() {
    let _rng = pam_infer::device_rng::lock();
    let Some(dir) = fixture_dir() else { return };
    let (case, expected) = read_case(&dir);
    let device = test_device();
    let config = PoseNetConfig::densefusion(case.num_points, case.num_obj);
    let estimator = load_estimator(&config, &dir.join("pose_model.pth"), &device).unwrap();
    let refiner_config = PoseRefineNetConfig::new(case.num_points, case.num_obj);
    let refiner =
        load_refiner(&refiner_config, &dir.join("pose_refine_model.pth"), &device).unwrap();

    let [h, w] = case.crop_hw;
    let n = case.num_points;
    let (img_shape, img) = expected.f32("img");
    assert_eq!(img_shape, vec![1, 3, h, w]);
    let (_, points) = expected.f32("points");
    let choose: Vec<i32> = expected
        .i64("choose")
        .into_iter()
        .map(|c| c as i32)
        .collect();
    assert_eq!(expected.i64("obj"), vec![case.obj_index]);

    let image = Tensor::<4>::from_data(TensorData::new(img, [1, 3, h, w]), &device);
    let points_t = Tensor::<3>::from_data(TensorData::new(points.clone(), [1, n, 3]), &device);
    let choose_t = Tensor::<2, Int>::from_data(TensorData::new(choose, [1, n]), &device);
    let obj =
        Tensor::<1, Int>::from_data(TensorData::new(vec![case.obj_index as i32], [1]), &device);
    let out = estimator.forward(image, points_t, choose_t, obj.clone());

    let checks = [
        ("pred_r", to_vec(out.rotation.clone()), 1e-5),
        ("pred_t", to_vec(out.translation.clone()), 1e-5),
        ("pred_c", to_vec(out.confidence.clone()), 1e-5),
        ("emb", to_vec(out.embedding.clone()), 1e-3),
    ];
    for (name, got, tol) in checks {
        let (_, want) = expected.f32(name);
        let diff = max_abs_diff(&got, &want);
        eprintln!("{name}: max |diff| {diff:e}");
        assert!(diff <= tol, "{name}: max |diff| {diff:e} > {tol:e}");
    }

    let cloud: Vec<[f32; 3]> = points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    let (pose0, _) = best_hypotheses(&out, &[&cloud])[0];
    let poses = expected.f64("poses");
    assert_eq!(poses.len(), 7 * (case.refine_iterations + 1));
    let d0 = pose_row_diff(pose0.to_row(), &poses[..7]);
    eprintln!("pose 0: max |diff| {d0:e}");
    assert!(d0 <= 1e-4, "estimator pose differs by {d0:e}");
    let history = refine(
        &refiner,
        &[&cloud],
        out.embedding,
        obj,
        &[pose0],
        case.refine_iterations,
    );
    for (k, step) in history.iter().enumerate() {
        let d = pose_row_diff(step[0].to_row(), &poses[7 * (k + 1)..7 * (k + 2)]);
        eprintln!("pose {}: max |diff| {d:e}", k + 1);
        assert!(
            d <= 1e-4,
            "pose after refinement {} differs by {d:e}",
            k + 1
        );
    }
}

#[test]
fn the_legacy_container_holds_the_same_refiner() {
    let _rng = pam_infer::device_rng::lock();
    let Some(dir) = fixture_dir() else { return };
    let legacy = dir.join("pose_refine_model_legacy.pth");
    if !legacy.is_file() {
        return; // cases given through PAM_DENSEFUSION_FIXTURE may omit it
    }
    let (case, _) = read_case(&dir);
    let device = test_device();
    let config = PoseRefineNetConfig::new(case.num_points, case.num_obj);
    let zip = load_refiner(&config, &dir.join("pose_refine_model.pth"), &device).unwrap();
    let old = load_refiner(&config, &legacy, &device).unwrap();
    let (a, b) = (collect(&zip, true), collect(&old, true));
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x, y, "{name} differs between the zip and legacy containers");
    }
}

#[test]
fn a_checkpoint_for_another_configuration_names_the_tensor_and_both_shapes() {
    let _rng = pam_infer::device_rng::lock();
    let Some(dir) = fixture_dir() else { return };
    let (case, _) = read_case(&dir);
    let device = test_device();
    // The YCB-sized refiner (K = 21) cannot take a LineMod (K = 13) checkpoint.
    let config = PoseRefineNetConfig::new(case.num_points, case.num_obj + 8);
    let err = load_refiner(&config, &dir.join("pose_refine_model.pth"), &device).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("head_r.fc3"), "{msg}");
    assert!(msg.contains(&format!("{}", 4 * case.num_obj)), "{msg}");
    assert!(
        msg.contains(&format!("{}", 4 * (case.num_obj + 8))),
        "{msg}"
    );
    // A refiner checkpoint is not an estimator.
    let est = PoseNetConfig::densefusion(case.num_points, case.num_obj);
    let err = load_estimator(&est, &dir.join("pose_refine_model.pth"), &device).unwrap_err();
    assert!(err.to_string().contains("Refiner"), "{err}");
}
