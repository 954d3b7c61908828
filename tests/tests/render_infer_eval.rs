//! The three crates in one run: `pam-render` writes a small BOP dataset of the built-in objects,
//! `pam-infer` estimates every annotated object from its ground-truth masks with freshly
//! initialised (CPU-sized) weights, writes a BOP results CSV and scores it. The weights are
//! untrained, so the scores are not checked; what is checked is that every piece reads what the
//! previous one wrote, with consistent ids, units and counts.

use burn::prelude::*;
use pam_infer::batch::{MaskSource, annotated_requests};
use pam_infer::eval::{EvalOptions, evaluate};
use pam_infer::pipeline::{ObjectRequest, PoseEstimator, RgbdFrame};
use pam_infer::weights::Weights;
use pam_infer::weights::card::random_init_card;
use scenes::bop::{BopSplit, PoseEstimate, read_results, write_results};
use scenes::catalogue::{Catalogue, CatalogueOptions};

#[test]
fn rendered_dataset_goes_through_the_pipeline_and_the_evaluation() {
    let dir = tempfile::tempdir().unwrap();
    pam_tests::render_builtin(dir.path(), [320, 240], 1, 2, 3);

    let catalogue =
        Catalogue::load(&dir.path().join("models"), &CatalogueOptions::default()).unwrap();
    let card = random_init_card(&catalogue, 200);
    let device = Device::default();
    let weights_dir = dir.path().join("weights");
    Weights::random(card, 5, &device)
        .save(&weights_dir)
        .unwrap();
    let estimator = PoseEstimator::load(&weights_dir, device).unwrap();
    assert!(estimator.weights.segmentation.is_some());

    let split = BopSplit::open(&dir.path().join("train_pbr")).unwrap();
    let mut estimates = Vec::new();
    let (mut instances, mut not_estimated) = (0, 0);
    for scene_id in split.scene_ids().unwrap() {
        let scene = split.scene(scene_id).unwrap();
        for im_id in scene.image_ids() {
            let frame = RgbdFrame::load_bop(&scene, im_id).unwrap();
            let requests = annotated_requests(&scene, im_id, MaskSource::Visib, &frame).unwrap();
            instances += requests.len();
            for out in estimator.estimate(&frame, &requests) {
                match out.result {
                    Ok(e) => {
                        assert!(e.pose.t_mm.is_finite() && e.pose.orthonormality_error() < 1e-6);
                        estimates.push(PoseEstimate {
                            scene_id,
                            im_id,
                            obj_id: out.obj_id,
                            score: e.confidence,
                            pose: e.pose,
                            time_s: out.time_s,
                        });
                    }
                    // Fully occluded targets have empty visible masks.
                    Err(_) => not_estimated += 1,
                }
            }
            // Without hints the segmentation network is asked; untrained, it may find nothing,
            // but it must answer for every object without failing the frame.
            let unhinted: Vec<ObjectRequest> = requests
                .iter()
                .map(|r| ObjectRequest {
                    obj_id: r.obj_id,
                    hint: None,
                })
                .collect();
            assert_eq!(estimator.estimate(&frame, &unhinted).len(), unhinted.len());
        }
    }
    assert!(instances > 0);
    assert!(estimates.len() + not_estimated == instances);
    assert!(
        estimates.len() >= instances / 2,
        "{} of {instances} estimated",
        estimates.len()
    );

    let csv = dir.path().join("results.csv");
    write_results(&csv, &estimates).unwrap();
    let read = read_results(&csv).unwrap();
    assert_eq!(read, estimates);
    let report = evaluate(&read, &split, &catalogue, &EvalOptions::default()).unwrap();
    assert_eq!(report.instances, instances);
    assert_eq!(report.missing, not_estimated);
    assert!(!report.objects.is_empty());
    let table = report.to_markdown();
    for object in &report.objects {
        let model = catalogue.get(object.obj_id).unwrap();
        assert_eq!(model.name, object.name);
        // The rendered dataset's models folder keeps the built-in names, and the report
        // shows them beside the BOP file names.
        assert!(!object.name.starts_with("obj_"), "{}", object.name);
        assert!(
            table.contains(&format!("| {} (obj_{:06})", object.name, object.obj_id)),
            "{} missing from\n{table}",
            model.label()
        );
    }
    let per_object: usize = report.objects.iter().map(|o| o.instances).sum();
    assert_eq!(per_object, instances);
}
