//! Two epochs in one process and one epoch, a stop and a resume give the same bytes: the
//! weights, the optimiser's moments, the schedule and the sample order all survive the stop,
//! at batch 1 and in batches.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::prelude::*;
use pam_infer::model::PoseNetConfig;
use pam_train::data::{BopSource, Loader, LoaderOptions, ObjectTable, Pastes, SampleOptions};
use pam_train::pose::{PoseRunData, PoseTrainingConfig, run_pose_training};
use scenes::catalogue::{Catalogue, CatalogueOptions};

fn train(data_dir: &Path, out: &Path, epochs: usize, resume: bool, batch_size: usize) {
    let catalogue = Catalogue::load(data_dir, &CatalogueOptions::default()).unwrap();
    let ids = catalogue.ids();
    let objects = Arc::new(ObjectTable::from_catalogue(&catalogue, &ids, 512, 0).unwrap());
    let options = SampleOptions {
        num_points: 50,
        num_model_points: 50,
        crop_scale: 0.4,
        ..SampleOptions::ycb().without_augmentation()
    };
    let source = Arc::new(BopSource::open(&data_dir.join("train_pbr")).unwrap());
    let loader = |seed| {
        Loader::new(
            source.clone(),
            objects.clone(),
            options,
            Pastes::none(),
            LoaderOptions {
                seed,
                workers: 1,
                ..LoaderOptions::default()
            },
        )
        .unwrap()
    };
    let (train, val) = (loader(1), loader(2));
    let estimator = PoseNetConfig::cpu(50, ids.len());
    let refiner = estimator.matching_refiner();
    let config = PoseTrainingConfig::new("test".into(), estimator, refiner, options)
        .with_accumulation(2)
        .with_batch_size(batch_size)
        .with_epochs(epochs)
        .with_max_samples_per_epoch(Some(4))
        .with_max_val_samples(Some(2))
        .with_seed(9);
    let data = PoseRunData {
        train: &train,
        val: &val,
        objects: &objects,
        catalogue: &catalogue,
        inputs: vec![],
    };
    run_pose_training(
        config,
        &data,
        out,
        resume,
        vec![Device::flex().autodiff()],
        false,
    )
    .unwrap();
}

/// The estimator of a run's `last/` weights, as bytes.
fn last_weights(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("last/estimator.safetensors")).unwrap()
}

/// Trains two epochs in one process (`runs/whole`) and one epoch, a stop and a resume
/// (`runs/split`), checks that both end with the same weights, and returns the two folders.
fn whole_and_resumed(data: &Path, runs: &Path, batch_size: usize) -> (PathBuf, PathBuf) {
    let (whole, split) = (runs.join("whole"), runs.join("split"));
    train(data, &whole, 2, false, batch_size);
    train(data, &split, 1, false, batch_size);
    train(data, &split, 2, true, batch_size);
    assert!(
        last_weights(&whole) == last_weights(&split),
        "resumed weights differ"
    );
    (whole, split)
}

#[test]
fn a_resumed_run_continues_exactly() {
    let _serial = pam_infer::device_rng::lock();
    let data = tempfile::tempdir().unwrap();
    super::render(data.path(), 1, 2, 11);
    let runs = tempfile::tempdir().unwrap();
    let (whole, split) = whole_and_resumed(data.path(), runs.path(), 1);
    let metrics = |dir: &Path| std::fs::read_to_string(dir.join("metrics.jsonl")).unwrap();
    let strip = |m: String| -> Vec<serde_json::Value> {
        m.lines()
            .map(|l| {
                let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                let o = v.as_object_mut().unwrap();
                o.remove("seconds");
                o.remove("samples_per_second");
                v
            })
            .collect()
    };
    assert_eq!(strip(metrics(&whole)), strip(metrics(&split)));
    // And the runs did train: the second epoch's weights differ from the first's.
    let first = tempfile::tempdir().unwrap();
    train(data.path(), first.path(), 1, false, 1);
    assert!(
        last_weights(first.path()) != last_weights(&whole),
        "the second epoch changed nothing"
    );
}

/// Batches of one crop size: every sample an epoch takes is trained (the partial batches at
/// its end too), and a resumed batched run continues exactly as well.
#[test]
fn a_batched_run_trains_every_sample_and_resumes_exactly() {
    let _serial = pam_infer::device_rng::lock();
    let data = tempfile::tempdir().unwrap();
    super::render(data.path(), 1, 2, 11);
    let runs = tempfile::tempdir().unwrap();
    let (whole, _) = whole_and_resumed(data.path(), runs.path(), 3);
    let text = std::fs::read_to_string(whole.join("metrics.jsonl")).unwrap();
    for line in text.lines() {
        let m: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(m["samples"], 4, "every sample of the epoch trained: {line}");
    }
    let one_by_one = runs.path().join("one");
    train(data.path(), &one_by_one, 2, false, 1);
    assert!(
        last_weights(&one_by_one) != last_weights(&whole),
        "batches of 3 gave the same weights as batch 1"
    );
}
