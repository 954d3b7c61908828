//! Inference on wgpu against flex on the same inputs and weights: the DenseFusion fixture's
//! estimator and refiner through the pipeline, PointNet + PAM and DGCNN + PAM. The wgpu
//! device is `$PAM_TEST_BACKEND` when it names one (`wgpu:cpu` for Mesa's lavapipe, as CI
//! runs it), else `wgpu`; its adapter is printed. Without an adapter the tests fail: a
//! `--features wgpu` test run is a request to test the GPU path.

use burn::prelude::*;
use burn::tensor::Distribution;
use pam_infer::backend::test_wgpu_device as wgpu_device;
use pam_infer::batch::{MaskSource, annotated_requests};
use pam_infer::model::classify::{ClassifierConfig, DgcnnConfig, PointNetConfig};
use pam_infer::pipeline::{
    ObjectEstimate, ObjectHint, ObjectRequest, PixelBox, PoseEstimator, RgbdFrame,
};
use pam_infer::weights::Weights;
use pam_infer::weights::card::random_init_card;
use pam_infer::weights::named::copy_onto;
use scenes::bop::BopSplit;
use scenes::catalogue::{Catalogue, CatalogueOptions};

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
    let _rng = pam_infer::device_rng::lock();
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
        assert_same_pose(x, y);
    }
}

/// Both backends estimated the object, to the same pose: rotations within 1e-4, translations
/// within 0.1 mm (1e-4 m), confidences within 1e-4.
fn assert_same_pose(x: &ObjectEstimate, y: &ObjectEstimate) {
    {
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

/// A frame `pam-render` draws of the built-in objects, through the pipeline with the same
/// random CPU-sized weights (and a SegNet) on both backends, the visible masks as hints.
#[test]
fn a_rendered_frame_through_the_pipeline_on_wgpu_gives_flex_poses() {
    let gpu = wgpu_device();
    let dir = tempfile::tempdir().unwrap();
    pam_tests::render_builtin(dir.path(), [320, 240], 1, 1, 11);
    let catalogue =
        Catalogue::load(&dir.path().join("models"), &CatalogueOptions::default()).unwrap();
    let card = random_init_card(&catalogue, 200);
    let weights_dir = dir.path().join("weights");
    Weights::random(card, 5, &Device::flex())
        .save(&weights_dir)
        .unwrap();
    let flex = PoseEstimator::load(&weights_dir, Device::flex()).unwrap();
    let wgpu = PoseEstimator::load(&weights_dir, gpu).unwrap();

    let split = BopSplit::open(&dir.path().join("train_pbr")).unwrap();
    let scene = split.scene(split.scene_ids().unwrap()[0]).unwrap();
    let im_id = scene.image_ids()[0];
    let frame = RgbdFrame::load_bop(&scene, im_id).unwrap();
    let requests = annotated_requests(&scene, im_id, MaskSource::Visib, &frame).unwrap();
    let (a, b) = (
        flex.estimate(&frame, &requests),
        wgpu.estimate(&frame, &requests),
    );
    let mut estimated = 0;
    for (x, y) in a.iter().zip(&b) {
        match (&x.result, &y.result) {
            (Ok(_), Ok(_)) => {
                assert_same_pose(x, y);
                estimated += 1;
            }
            (Err(p), Err(q)) => assert_eq!(p, q, "object {}", x.obj_id),
            _ => panic!(
                "object {}: {:?} on flex, {:?} on wgpu",
                x.obj_id, x.result, y.result
            ),
        }
    }
    assert!(estimated > 0, "no object of the frame was estimated");
    // Without hints the SegNet finds the objects: the same answer on both backends.
    let unhinted: Vec<ObjectRequest> = requests
        .iter()
        .map(|r| ObjectRequest {
            obj_id: r.obj_id,
            hint: None,
        })
        .collect();
    let (a, b) = (
        flex.estimate(&frame, &unhinted),
        wgpu.estimate(&frame, &unhinted),
    );
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            x.result.is_ok(),
            y.result.is_ok(),
            "object {} without a hint",
            x.obj_id
        );
    }
}
