//! Inference on wgpu against flex on the same inputs and weights: the DenseFusion fixture's
//! estimator and refiner through the pipeline, PointNet + PAM and DGCNN + PAM. The wgpu
//! device is `$PAM_TEST_BACKEND` when it names one (`wgpu:cpu` for Mesa's lavapipe, as CI
//! runs it), else `wgpu`; its adapter is printed. Without an adapter the tests fail: a
//! `--features wgpu` test run is a request to test the GPU path.

use burn::prelude::*;
use burn::tensor::Distribution;
use pam_infer::backend::test_wgpu_device as wgpu_device;
use pam_infer::model::classify::{ClassifierConfig, DgcnnConfig, PointNetConfig};
use pam_infer::pipeline::{ObjectHint, ObjectRequest, PixelBox, PoseEstimator};
use pam_infer::weights::named::copy_onto;

use crate::common;
use crate::pipeline::{estimator, frame};

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
}

/// `a` and `b` agree within `tolerance` times the largest magnitude of `a`.
fn assert_close(what: &str, a: &[f32], b: &[f32], tolerance: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = a.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tolerance * scale,
            "{what}[{k}]: flex {x}, wgpu {y} (scale {scale})"
        );
    }
}

#[test]
fn the_densefusion_pipeline_on_wgpu_gives_flex_poses() {
    let _rng = pam_infer::device_rng::turn();
    let Some(dir) = common::shared("fixtures/densefusion-linemod") else {
        return;
    };
    let gpu = wgpu_device();
    let (flex, _a) = estimator(&dir, &Device::flex());
    let (wgpu, _b): (PoseEstimator, _) = estimator(&dir, &gpu);
    let (frame, mask, _) = frame();
    let requests = [
        ObjectRequest {
            obj_id: 1,
            hint: Some(ObjectHint::Mask(mask)),
        },
        ObjectRequest {
            obj_id: 6,
            hint: Some(ObjectHint::Box(PixelBox::new(300, 340, 400, 470))),
        },
    ];
    let a = flex.estimate(&frame, &requests);
    let b = wgpu.estimate(&frame, &requests);
    for (x, y) in a.iter().zip(&b) {
        let (x, y) = (x.result.as_ref().unwrap(), y.result.as_ref().unwrap());
        assert_eq!(x.iterations, y.iterations);
        let (rx, ry) = (x.pose.r_row_major(), y.pose.r_row_major());
        for (k, (p, q)) in rx.iter().zip(&ry).enumerate() {
            assert!((p - q).abs() <= 1e-4, "rotation [{k}]: flex {p}, wgpu {q}");
        }
        // Translations in millimetres; 1e-4 m is 0.1 mm.
        let dt = (x.pose.t_mm - y.pose.t_mm).abs().max_element();
        assert!(
            dt <= 0.1,
            "translation: flex {} mm, wgpu {} mm",
            x.pose.t_mm,
            y.pose.t_mm
        );
        assert!((x.confidence - y.confidence).abs() <= 1e-4 * x.confidence.abs().max(1.0));
    }
}

#[test]
fn pointnet_and_dgcnn_with_pam_on_wgpu_give_flex_logits() {
    let gpu = wgpu_device();
    let flex = Device::flex();
    let _rng = pam_infer::device_rng::seeded(&flex, 8);
    let points = Tensor::<3>::random([2, 3, 64], Distribution::Normal(0.0, 1.0), &flex);
    for (name, config) in [
        (
            "PointNet + PAM",
            ClassifierConfig::PointNet(PointNetConfig::new()),
        ),
        (
            "DGCNN + PAM",
            ClassifierConfig::Dgcnn(DgcnnConfig::new().with_k(8)),
        ),
    ] {
        let net = config.init(&flex);
        let on_gpu = copy_onto(&net, config.init(&gpu)).unwrap();
        let a = values(net.forward(points.clone()));
        let b = values(on_gpu.forward(points.clone().to_device(&gpu)));
        assert_close(name, &a, &b, 1e-4);
    }
}
