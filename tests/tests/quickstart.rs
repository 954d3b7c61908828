//! The README's main command, tiny: render -> train the pose network and the segmentation ->
//! export -> estimate with pam-infer from true and from predicted masks -> evaluate ->
//! overlays -> reports, with every stage's output checked from the files it wrote, and the
//! reports loaded in headless Chromium.

use burn::prelude::*;
use pam_infer::pipeline::PoseEstimator;
use pam_train::quickstart::{Quickstart, run_quickstart};
use scenes::bop::{BopSplit, read_results};

#[test]
fn quickstart_runs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    // PAM_KEEP_QUICKSTART=DIR keeps the outputs (and the screenshots) there to look at.
    let out = std::env::var_os("PAM_KEEP_QUICKSTART")
        .map_or_else(|| dir.path().join("qs"), std::path::PathBuf::from);
    let q = Quickstart {
        train_scenes: 2,
        test_scenes: 1,
        views_per_scene: 2,
        image_size: Some([320, 240]),
        epochs: 2,
        samples_per_epoch: 6,
        val_samples: 4,
        num_points: 100,
        seg_epochs: 1,
        seg_samples_per_epoch: 4,
        seg_val_samples: 2,
        overlays: 2,
        progress: false,
        ..Quickstart::new(out)
    };
    let report = run_quickstart(&q).unwrap();

    // Rendering: two BOP splits with ground truth of the three objects.
    assert_eq!(report.frames_rendered, 2 * 2 + 2);
    let train = BopSplit::open(&report.train_dir).unwrap();
    let test = BopSplit::open(&report.test_dir).unwrap();
    assert_eq!(train.scene_ids().unwrap().len(), 2);
    let test_scene = test.scene(test.scene_ids().unwrap()[0]).unwrap();
    assert_eq!(test_scene.image_ids().len(), 2);
    let annotated: Vec<u32> = test_scene
        .image_ids()
        .iter()
        .flat_map(|&im| {
            test_scene
                .gt(im)
                .iter()
                .map(|g| g.obj_id)
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(
        annotated.iter().all(|id| q.objects.contains(id)),
        "{annotated:?}"
    );

    // Training: one metrics line and one checkpoint per epoch, finite losses.
    let metrics = std::fs::read_to_string(report.run_dir.join("metrics.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = metrics
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["epoch"], i + 1);
        assert!(l["train_loss"].as_f64().unwrap().is_finite());
        assert!(l["val_distance_m"].as_f64().unwrap() > 0.0);
        assert_eq!(l["samples"], 6);
    }
    assert!(
        report
            .run_dir
            .join("checkpoints/epoch-0002/state.json")
            .is_file()
    );
    assert_eq!(report.training.epochs.len(), 2);

    // Export: the best weights load in pam-infer as they are, with the run's classes.
    let estimator = PoseEstimator::load(&report.weights_dir, Device::flex()).unwrap();
    let classes: Vec<u32> = estimator
        .weights
        .card
        .objects
        .iter()
        .map(|o| o.obj_id)
        .collect();
    assert_eq!(classes, q.objects);
    assert_eq!(estimator.weights.card.estimator.num_points, 100);

    // Estimation: one finite pose per annotated instance of the test split.
    let results = read_results(&report.results_csv).unwrap();
    assert_eq!(results.len(), annotated.len());
    assert_eq!(report.estimated, annotated.len());
    for r in &results {
        assert!(q.objects.contains(&r.obj_id));
        assert!(r.pose.t_mm.is_finite() && r.pose.r.is_finite());
        assert!(
            r.pose.t_mm.z > 0.0,
            "an object behind the camera: {:?}",
            r.pose.t_mm
        );
    }

    // Evaluation: every instance scored, the report written.
    let evaluated: usize = report.eval.objects.iter().map(|o| o.instances).sum();
    assert_eq!(evaluated, annotated.len());
    assert!(report.eval.objects.iter().all(|o| o.missing == 0));
    let md = std::fs::read_to_string(&report.eval_md).unwrap();
    assert!(md.contains("ADD(-S)"), "{md}");
    // The objects by their built-in names beside their BOP file names.
    for o in &report.eval.objects {
        let label = format!("{} (obj_{:06})", o.name, o.obj_id);
        assert!(
            !o.name.starts_with("obj_") && md.contains(&label),
            "{label}: {md}"
        );
    }

    // Overlays: PNGs of the test images' size, and the colour key naming each object.
    assert_eq!(report.overlays, 2);
    let mut pngs = 0;
    for entry in std::fs::read_dir(&report.overlays_dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            continue;
        }
        let img = image::open(&path).unwrap();
        assert_eq!((img.width(), img.height()), (320, 240));
        pngs += 1;
    }
    assert_eq!(pngs, 2);
    let legend = std::fs::read_to_string(report.overlays_dir.join("legend.md")).unwrap();
    for o in &report.eval.objects {
        assert!(
            legend.contains(&format!("{} (obj_{:06})", o.name, o.obj_id)),
            "{legend}"
        );
    }
    assert!(report.summary().contains("weights:"));

    // The segmentation: trained, added to the weights, scored on every test frame; the
    // poses estimated again from its masks and scored beside the others.
    assert!(estimator.weights.card.segmentation.is_some());
    let seg_lines = std::fs::read_to_string(report.seg_run_dir.join("metrics.jsonl")).unwrap();
    assert_eq!(seg_lines.lines().count(), 1);
    assert_eq!(report.segmentation.images, 2);
    let segmented: usize = report
        .eval_segmented
        .objects
        .iter()
        .map(|o| o.instances)
        .sum();
    assert_eq!(segmented, annotated.len());
    assert!(report.segmented_csv.is_file());
    for text in [
        "predicted masks",
        "## Segmentation",
        "# With the segmentation's masks",
    ] {
        assert!(md.contains(text), "{text}: {md}");
    }

    // Curves beside the metrics of both runs; the report folder with its pages.
    assert!(report.run_dir.join("curves.svg").is_file());
    assert!(report.seg_run_dir.join("curves.svg").is_file());
    let root = report.report_index.parent().unwrap().to_path_buf();
    let pages = [
        "index.html",
        "dataset/index.html",
        "pose-run/index.html",
        "seg-run/index.html",
        "eval/index.html",
        "eval-segmented/index.html",
    ];
    for p in pages {
        assert!(root.join(p).is_file(), "{p}");
    }
    assert!(
        report
            .summary()
            .contains(&report.report_index.display().to_string())
    );

    // Each page in a real browser: no console errors, every image loaded, and the numbers of
    // the files it was made from on the page.
    let Some(browser) = pam_tests::browser::chromium() else {
        return;
    };
    let auc = format!("{:.2}", report.eval.mean.auc_adi_pct);
    assert!(md.contains(&auc), "{auc}: {md}");
    let frames = report.frames_rendered - 2;
    let expected: [(&str, Vec<String>); 6] = [
        (
            "index.html",
            vec![auc.clone(), "Segmentation on the test frames".into()],
        ),
        (
            "dataset/index.html",
            vec![format!("<td>{frames}</td>"), "dataset.svg".into()],
        ),
        (
            "pose-run/index.html",
            vec!["<td>2 (estimator)</td>".into(), "curves.svg".into()],
        ),
        ("seg-run/index.html", vec!["<td>1</td>".into()]),
        (
            "eval/index.html",
            vec![auc.clone(), "errors.svg".into(), "worst/00.jpg".into()],
        ),
        (
            "eval-segmented/index.html",
            vec![format!("{:.2}", report.eval_segmented.mean.auc_adi_pct)],
        ),
    ];
    for (page, texts) in expected {
        let shot = root.join(page.replace('/', "-").replace(".html", ".png"));
        let loaded = pam_tests::browser::load(&browser, &root.join(page), &shot, 1600);
        assert!(
            loaded.console_errors.is_empty(),
            "{page}: {:?}",
            loaded.console_errors
        );
        assert_eq!(loaded.broken_images(), Some(0), "{page}");
        for t in texts {
            assert!(loaded.dom.contains(&t), "{page} does not show {t}");
        }
        let png = image::open(&shot).unwrap();
        assert_eq!(png.width(), 1280, "{page}");
    }
}
