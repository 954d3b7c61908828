//! The estimation pipeline end to end on a synthetic RGB-D frame, with DenseFusion's fixture
//! weights (random, so the poses mean nothing; what is checked is the plumbing): weights folders
//! round-trip, objects batched in one pass give what they give one at a time, and unusable
//! objects are reported with their reason while the others are still estimated.

use burn::prelude::*;
use image::{GrayImage, Luma, Rgb, RgbImage};
use pam_infer::pipeline::{
    NotEstimated, ObjectHint, ObjectRequest, PixelBox, PoseEstimator, RgbdFrame,
};
use pam_infer::weights::Weights;
use pam_infer::weights::densefusion::import;
use pam_infer::weights::named::collect;
use scenes::catalogue::Dataset;

use crate::common;

/// A 640x480 frame: a textured plane at 900 mm with two raised blocks at 800 mm.
pub fn frame() -> (RgbdFrame, GrayImage, GrayImage) {
    let (w, h) = (640, 480);
    let rgb = RgbImage::from_fn(w, h, |u, v| {
        Rgb([
            (u * 7 % 256) as u8,
            (v * 5 % 256) as u8,
            ((u + v) % 256) as u8,
        ])
    });
    let mut a = GrayImage::new(w, h);
    let mut b = GrayImage::new(w, h);
    let mut depth = vec![900.0f32; (w * h) as usize];
    for v in 0..h {
        for u in 0..w {
            if (200..260).contains(&u) && (150..230).contains(&v) {
                a.put_pixel(u, v, Luma([255]));
                depth[(v * w + u) as usize] = 800.0 + (u - 200) as f32 * 0.5;
            }
            if (400..470).contains(&u) && (300..340).contains(&v) {
                b.put_pixel(u, v, Luma([255]));
                depth[(v * w + u) as usize] = 820.0 - (v - 300) as f32 * 0.3;
            }
        }
    }
    let frame = RgbdFrame::new(rgb, depth, scenes::Intrinsics::LINEMOD).unwrap();
    (frame, a, b)
}

pub fn estimator(dir: &std::path::Path, device: &Device) -> (PoseEstimator, tempfile::TempDir) {
    let weights = import(
        &dir.join("pose_model.pth"),
        Some(&dir.join("pose_refine_model.pth")),
        Dataset::LineMod,
        device,
    )
    .unwrap();
    let out = tempfile::tempdir().unwrap();
    weights.save(out.path()).unwrap();
    let loaded = PoseEstimator::load(out.path(), device.clone()).unwrap();
    // The folder holds exactly the imported tensors.
    let (x, y) = (
        collect(&weights.estimator, true),
        collect(&loaded.weights.estimator, true),
    );
    assert_eq!(x, y);
    assert_eq!(loaded.weights.card, weights.card);
    (loaded, out)
}

#[test]
fn batched_objects_match_one_at_a_time_and_bad_objects_get_reasons() {
    let _rng = pam_infer::device_rng::lock();
    let Some(dir) = common::shared("fixtures/densefusion-linemod") else {
        return;
    };
    let device = Device::default();
    let (est, _folder) = estimator(&dir, &device);
    let (frame, mask_a, mask_b) = frame();
    let ape = 1; // LineMod ids in the card: 1 (ape), 2, 4, ...
    let cat = 6;
    let good_a = ObjectRequest {
        obj_id: ape,
        hint: Some(ObjectHint::Mask(mask_a.clone())),
    };
    let good_b = ObjectRequest {
        obj_id: cat,
        hint: Some(ObjectHint::Box(PixelBox::new(300, 340, 400, 470))),
    };

    let mut zero_depth = frame.depth_mm().to_vec();
    let (rgb, _, k) = (frame.rgb().clone(), (), *frame.intrinsics());
    for v in 150..230 {
        for u in 200..260 {
            zero_depth[v * 640 + u] = if u % 2 == 0 { 0.0 } else { f32::NAN };
        }
    }
    let holes = RgbdFrame::new(rgb, zero_depth, k).unwrap();

    let batch = est.estimate(
        &frame,
        &[
            good_a.clone(),
            ObjectRequest {
                obj_id: 2,
                hint: Some(ObjectHint::Mask(GrayImage::new(640, 480))),
            },
            ObjectRequest {
                obj_id: 3,
                hint: Some(ObjectHint::Mask(mask_b.clone())),
            },
            ObjectRequest {
                obj_id: 4,
                hint: None,
            },
            ObjectRequest {
                obj_id: 5,
                hint: Some(ObjectHint::Mask(GrayImage::new(64, 48))),
            },
            good_b.clone(),
        ],
    );
    assert_eq!(batch.len(), 6);
    assert_eq!(batch[1].result, Err(NotEstimated::EmptyMask));
    assert!(
        matches!(&batch[2].result, Err(NotEstimated::InvalidInput(m)) if m.contains("object 3")),
        "{:?}",
        batch[2]
    );
    assert!(matches!(batch[3].result, Err(NotEstimated::NotDetected(_))));
    assert!(matches!(
        batch[4].result,
        Err(NotEstimated::InvalidInput(_))
    ));
    let a = batch[0].result.as_ref().expect("object a estimated");
    let b = batch[5].result.as_ref().expect("object b estimated");
    assert_eq!(
        a.iterations, 4,
        "the LineMod card runs DenseFusion's 4 iterations"
    );
    assert!(a.pose.orthonormality_error() < 1e-9);

    for (request, batched) in [(good_a.clone(), a), (good_b, b)] {
        let alone = est.estimate(&frame, &[request]);
        let alone = alone[0].result.as_ref().unwrap();
        let (dr, dt) = alone.pose.distance_to(&batched.pose);
        assert!(
            dr < 1e-5 && dt < 1e-3,
            "batched vs alone differ: {dr} rad, {dt} mm"
        );
        assert!((alone.confidence - batched.confidence).abs() < 1e-6);
    }

    // All depth in the mask missing (zeros and NaNs): not estimated, no crash.
    let out = est.estimate(&holes, &[good_a]);
    assert!(
        matches!(
            out[0].result,
            Err(NotEstimated::NoValidDepth {
                object_pixels: 4800
            })
        ),
        "{:?}",
        out[0]
    );
}

#[test]
fn a_weights_folder_for_another_configuration_names_the_tensor() {
    let _rng = pam_infer::device_rng::lock();
    let Some(dir) = common::shared("fixtures/densefusion-linemod") else {
        return;
    };
    let device = Device::default();
    let (_, folder) = estimator(&dir, &device);
    // Claim a YCB-sized head in the card: the LineMod tensors no longer fit.
    let card_path = folder.path().join("card.json");
    let mut card: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&card_path).unwrap()).unwrap();
    card["estimator"]["head"] = serde_json::json!([320, 256, 128]);
    std::fs::write(&card_path, serde_json::to_vec(&card).unwrap()).unwrap();
    let err = Weights::load(folder.path(), &device)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("estimator.safetensors") && err.contains("head_"),
        "{err}"
    );
    assert!(err.contains("320") && err.contains("640"), "{err}");
}
