//! `seg-eval` end to end on a split `pam-render` draws: an untrained SegNet through the library
//! call and the CLI (the figures mean nothing; the counts and files are checked), the ground
//! truth fed back as the prediction (every figure is perfect), and bad input named.

use burn::prelude::*;
use pam_infer::batch::segmented_requests;
use pam_infer::pipeline::{ObjectHint, PoseEstimator, RgbdFrame};
use pam_infer::seg_eval::{SegEvalOptions, evaluate_segmentation, evaluate_split_with};
use pam_infer::segmentation::InstanceOptions;
use pam_infer::weights::Weights;
use pam_infer::weights::card::random_init_card;
use scenes::bop::{BopSplit, layout};
use scenes::catalogue::{Catalogue, CatalogueOptions};

#[test]
fn seg_eval_on_a_rendered_split_counts_every_pixel_and_the_oracle_scores_perfectly() {
    let dir = tempfile::tempdir().unwrap();
    pam_tests::render_builtin(dir.path(), [160, 120], 1, 2, 3);
    let catalogue =
        Catalogue::load(&dir.path().join("models"), &CatalogueOptions::default()).unwrap();
    let card = random_init_card(&catalogue, 50);
    let device = Device::default();
    let weights_dir = dir.path().join("weights");
    let weights = {
        let _rng = pam_infer::device_rng::lock();
        let weights = Weights::random(card, 5, &device);
        weights.save(&weights_dir).unwrap();
        weights
    };
    let net = weights.segmentation.as_ref().unwrap();
    let objects = &weights.card.objects;
    let split_dir = dir.path().join("train_pbr");
    let split = BopSplit::open(&split_dir).unwrap();
    let options = SegEvalOptions::default();

    // The untrained network: every pixel of both images is counted once.
    let report = evaluate_segmentation(net, 1.0, &device, objects, &split, &options).unwrap();
    assert_eq!(report.images, 2);
    assert_eq!(report.counts.pixels, 2 * 160 * 120);
    assert_eq!(report.counts.truth.iter().sum::<u64>(), 2 * 160 * 120);
    assert_eq!(report.counts.predicted.iter().sum::<u64>(), 2 * 160 * 120);
    let markdown = report.to_markdown();
    assert!(markdown.contains("background excluded"), "{markdown}");
    for c in &report.classes {
        assert!(
            markdown.contains(&format!("| {} (obj_{:06}) |", c.name, c.obj_id)),
            "{markdown}"
        );
    }

    // The ground truth as the prediction: IoU 1 for every class it shows, every instance found.
    let oracle = evaluate_split_with(
        &split,
        objects,
        &SegEvalOptions {
            instances: InstanceOptions {
                min_pixels: 1,
                ..Default::default()
            },
            ..Default::default()
        },
        |frame| Ok(frame.truth.clone()),
    )
    .unwrap();
    let (instances, found) = oracle.instances();
    assert!(instances > 0, "the rendered frames show no object");
    assert_eq!(found, instances, "{}", oracle.to_markdown());
    assert_eq!(oracle.instances_found(), Some(1.0));
    assert_eq!(oracle.pixel_accuracy(), Some(1.0));
    assert_eq!(oracle.mean_iou(), Some(1.0));
    assert_eq!(oracle.background_iou(), Some(1.0));
    for c in &oracle.classes {
        let iou = oracle.iou(c);
        assert!(iou.is_none() || iou == Some(1.0), "{}: {iou:?}", c.name);
    }
    assert_eq!(oracle.counts.truth, report.counts.truth);
    // An all-background prediction finds nothing and has no object IoU above 0.
    let blank = evaluate_split_with(&split, objects, &options, |frame| {
        let mut labels = frame.truth.clone();
        labels.labels.fill(0);
        Ok(labels)
    })
    .unwrap();
    assert_eq!(blank.instances_found(), Some(0.0));
    assert_eq!(blank.mean_iou(), Some(0.0));

    // The CLI writes the Markdown and the JSON.
    let (md, json) = (dir.path().join("seg.md"), dir.path().join("seg.json"));
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_pam-infer"))
        .arg("seg-eval")
        .arg("--weights")
        .arg(&weights_dir)
        .arg("--split")
        .arg(&split_dir)
        .arg("--max-images")
        .arg("1")
        .arg("--out")
        .arg(&md)
        .arg("--json")
        .arg(&json)
        .status()
        .unwrap();
    assert!(status.success());
    assert!(
        std::fs::read_to_string(&md)
            .unwrap()
            .contains("# Segmentation")
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(json["images"], 1);
    assert_eq!(json["pixels"], 160 * 120);
    assert_eq!(json["mean_iou_excludes_background"], true);

    // `run --masks segment`: one request per predicted instance region, largest first, each
    // an object of the card.
    let scene_id = split.scene_ids().unwrap()[0];
    let scene = split.scene(scene_id).unwrap();
    let im_id = scene.image_ids()[0];
    let estimator = PoseEstimator::load(&weights_dir, device.clone()).unwrap();
    let frame = RgbdFrame::load_bop(&scene, im_id).unwrap();
    let few = InstanceOptions {
        min_pixels: 1,
        ..Default::default()
    };
    let requests = segmented_requests(&estimator, &frame, &few).unwrap();
    assert!(
        !requests.is_empty(),
        "an untrained network labels some pixels"
    );
    let sizes: Vec<usize> = requests
        .iter()
        .map(|r| match &r.hint {
            Some(ObjectHint::Mask(m)) => m.pixels().filter(|p| p.0[0] > 0).count(),
            other => panic!("{other:?}"),
        })
        .collect();
    assert!(sizes.windows(2).all(|w| w[0] >= w[1]), "{sizes:?}");
    assert!(
        requests
            .iter()
            .all(|r| objects.iter().any(|o| o.obj_id == r.obj_id))
    );

    // A missing visible mask is an error naming the file.
    let mask = layout::mask_visib_path(scene.dir(), im_id, 0);
    std::fs::remove_file(&mask).unwrap();
    let err = evaluate_split_with(&split, objects, &options, |f| Ok(f.truth.clone()))
        .unwrap_err()
        .to_string();
    let name = mask.file_name().unwrap().to_str().unwrap();
    assert!(err.contains(name), "{err}");
    // A network whose classes do not fit the class list is refused.
    let err = evaluate_segmentation(net, 1.0, &device, &objects[1..], &split, &options)
        .unwrap_err()
        .to_string();
    assert!(err.contains("classes"), "{err}");
}
