//! Whole runs on a tiny rendered dataset: resuming gives the network of an uninterrupted
//! run (training on seeded crops), the config guards a run folder, and the best network
//! merges into a pam-infer weights folder.

use std::path::Path;

use burn::prelude::*;
use pam_infer::model::PoseNetConfig;
use pam_infer::model::segnet::SegNetConfig;
use pam_infer::weights::card::catalogue_objects;
use pam_infer::weights::native::{SEGMENTATION_FILE, read_safetensors};
use pam_infer::weights::{ModelCard, Provenance, Weights};
use pam_train::seg::data::SegFrames;
use pam_train::seg::{
    SegRunSummary, SegTrainingConfig, export_into, run_seg_training, run_seg_training_on,
};

use crate::common::{lock_device_rng, render_tiny};
use crate::shared::copy_tree;

fn tiny_config(objects: usize, epochs: usize) -> SegTrainingConfig {
    SegTrainingConfig::new(SegNetConfig::new(objects + 1).with_width(4))
        .with_learning_rate(1e-3)
        .with_batch_size(2)
        .with_epochs(epochs)
        .with_samples_per_epoch(Some(3))
        .with_val_samples(Some(2))
        .with_seed(21)
        .with_augment(pam_train::seg::SegAugmentConfig::new().with_pixel_noise_sigma(3.0))
}

/// [`tiny_config`] training on 32x32 crops of the 80x60 frames.
fn cropped(objects: usize, epochs: usize) -> SegTrainingConfig {
    tiny_config(objects, epochs).with_train_crop(Some([32, 32]))
}

/// The two runs (folder, summary) end with the same network after `epochs` epochs, bit for
/// bit, and logged the same epochs.
fn assert_same_run(a: (&Path, &SegRunSummary), b: (&Path, &SegRunSummary), epochs: usize) {
    assert!(
        checkpoint_net(a.0, epochs) == checkpoint_net(b.0, epochs),
        "the resumed run's network differs from the uninterrupted run's"
    );
    assert_eq!(b.1.epochs.len(), epochs);
    for (x, y) in a.1.epochs.iter().zip(&b.1.epochs) {
        assert_eq!(x.epoch, y.epoch);
        assert_eq!(x.learning_rate, y.learning_rate);
        assert_eq!(x.train_ce, y.train_ce);
        assert_eq!(x.val_ce, y.val_ce);
        assert_eq!(x.val_iou, y.val_iou);
        assert_eq!(x.best, y.best);
    }
}

fn checkpoint_net(run: &Path, epoch: usize) -> Vec<u8> {
    std::fs::read(
        run.join(format!("checkpoints/epoch-{epoch:04}"))
            .join(SEGMENTATION_FILE),
    )
    .unwrap()
}

fn metric_lines(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_resumed_run_ends_where_an_uninterrupted_one_does() {
    let _turn = lock_device_rng();
    let data = tempfile::tempdir().unwrap();
    let objects = render_tiny(data.path(), 2, 5);
    let split = data.path().join("train_pbr");
    let frames = SegFrames::open_bop(&split).unwrap();
    assert_eq!(frames.len(), 4);
    let device = Device::default();
    let runs = tempfile::tempdir().unwrap();
    let (a, b) = (runs.path().join("a"), runs.path().join("b"));

    let whole = run_seg_training(
        &cropped(objects.len(), 3),
        &split,
        &split,
        &objects,
        &a,
        false,
        &device,
    )
    .unwrap();
    let part = run_seg_training_on(
        &cropped(objects.len(), 2),
        &frames,
        &frames,
        &objects,
        &b,
        false,
        &device,
    )
    .unwrap();
    assert_eq!(part.epochs.len(), 2);
    let resumed = run_seg_training_on(
        &cropped(objects.len(), 3),
        &frames,
        &frames,
        &objects,
        &b,
        true,
        &device,
    )
    .unwrap();

    // Training moved the network, and both runs moved it the same way, bit for bit.
    assert!(
        checkpoint_net(&a, 2) != checkpoint_net(&a, 3),
        "epoch 3 changed nothing"
    );
    assert_same_run((&a, &whole), (&b, &resumed), 3);
    assert_eq!(whole.best_epoch, resumed.best_epoch);
    // One metrics line per epoch, in order, in both folders.
    for run in [&a, &b] {
        let epochs: Vec<u64> = metric_lines(run)
            .iter()
            .map(|m| m["epoch"].as_u64().unwrap())
            .collect();
        assert_eq!(epochs, vec![1, 2, 3]);
    }
    // The best network is the best epoch's checkpoint.
    let best = whole.best_epoch.unwrap();
    assert!(
        whole
            .epochs
            .iter()
            .all(|m| m.val_ce >= whole.best().unwrap().val_ce)
    );
    let best_tensors = read_safetensors(&a.join("best").join(SEGMENTATION_FILE)).unwrap();
    let epoch_dir = a.join(format!("checkpoints/epoch-{best:04}"));
    if epoch_dir.is_dir() {
        assert_eq!(
            best_tensors,
            read_safetensors(&epoch_dir.join(SEGMENTATION_FILE)).unwrap()
        );
    }
    // Resuming a finished run trains nothing more.
    let again = run_seg_training_on(
        &cropped(objects.len(), 3),
        &frames,
        &frames,
        &objects,
        &b,
        true,
        &device,
    )
    .unwrap();
    assert_eq!(again.epochs, resumed.epochs);
    assert!(checkpoint_net(&b, 3) == checkpoint_net(&a, 3));
    // The crops reach the network: on whole frames the same run ends elsewhere.
    let c = runs.path().join("c");
    run_seg_training_on(
        &tiny_config(objects.len(), 3),
        &frames,
        &frames,
        &objects,
        &c,
        false,
        &device,
    )
    .unwrap();
    assert!(checkpoint_net(&c, 3) != checkpoint_net(&a, 3));
}

/// A run whose rate decays along the cosine, killed after its second epoch (its last
/// checkpoint removed) and resumed, ends with the uninterrupted run's network and rates.
#[test]
fn a_killed_cosine_run_resumes_on_its_schedule() {
    let _turn = lock_device_rng();
    let data = tempfile::tempdir().unwrap();
    let objects = render_tiny(data.path(), 2, 5);
    let frames = SegFrames::open_bop(&data.path().join("train_pbr")).unwrap();
    let device = Device::default();
    let runs = tempfile::tempdir().unwrap();
    let (a, b) = (runs.path().join("a"), runs.path().join("b"));
    let config = cropped(objects.len(), 3).with_cosine_decay(true);
    let train = |dir: &Path, resume: bool| {
        run_seg_training_on(&config, &frames, &frames, &objects, dir, resume, &device).unwrap()
    };
    let whole = train(&a, false);
    // The rate falls along the cosine: 3 images an epoch in steps of 2, so each epoch's last
    // step starts after 2 of its images, of the run's 9.
    for m in &whole.epochs {
        let expected = config.learning_rate_at((m.epoch - 1) * 3 + 2, 9);
        assert_eq!(m.learning_rate, expected, "epoch {}", m.epoch);
    }
    assert!(
        whole
            .epochs
            .windows(2)
            .all(|w| w[1].learning_rate < w[0].learning_rate)
    );
    copy_tree(&a, &b);
    std::fs::remove_dir_all(b.join("checkpoints/epoch-0003")).unwrap();
    let resumed = train(&b, true);
    assert_same_run((&a, &whole), (&b, &resumed), 3);
}

#[test]
fn a_run_folder_keeps_its_config() {
    let _turn = lock_device_rng();
    let data = tempfile::tempdir().unwrap();
    let objects = render_tiny(data.path(), 1, 9);
    let frames = SegFrames::open_bop(&data.path().join("train_pbr")).unwrap();
    let device = Device::default();
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let config = tiny_config(objects.len(), 1).with_samples_per_epoch(Some(1));
    run_seg_training_on(&config, &frames, &frames, &objects, &run, false, &device).unwrap();
    // Starting again over it is refused; resuming with another learning rate too, naming it.
    assert!(
        run_seg_training_on(&config, &frames, &frames, &objects, &run, false, &device).is_err()
    );
    let err = run_seg_training_on(
        &config.clone().with_learning_rate(0.5),
        &frames,
        &frames,
        &objects,
        &run,
        true,
        &device,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("learning_rate"), "{err}");
    // Other objects than the run's: refused.
    let fewer = &objects[..objects.len() - 1];
    let other = tiny_config(fewer.len(), 1).with_samples_per_epoch(Some(1));
    assert!(run_seg_training_on(&other, &frames, &frames, fewer, &run, true, &device).is_err());
    // A config for another number of classes than the objects: refused before any work.
    let err = run_seg_training_on(
        &other,
        &frames,
        &frames,
        &objects,
        &out.path().join("x"),
        false,
        &device,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("segnet.num_classes"), "{err}");
    // The network's input scale is the export's business: a training config that sets it is
    // refused, naming it.
    let mut scaled = tiny_config(objects.len(), 1);
    scaled.segnet = scaled.segnet.with_input_scale(0.5);
    let err = run_seg_training_on(
        &scaled,
        &frames,
        &frames,
        &objects,
        &out.path().join("y"),
        false,
        &device,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("segnet.input_scale"), "{err}");
}

#[test]
fn the_best_network_merges_into_a_weights_folder() {
    let _turn = lock_device_rng();
    let data = tempfile::tempdir().unwrap();
    let objects = render_tiny(data.path(), 1, 13);
    let split = data.path().join("train_pbr");
    let device = Device::default();
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let config = tiny_config(objects.len(), 1)
        .with_samples_per_epoch(Some(2))
        .with_image_scale(0.5);
    let summary =
        run_seg_training(&config, &split, &split, &objects, &run, false, &device).unwrap();
    assert_eq!(summary.best_epoch, Some(1));
    assert_eq!(summary.best_dir, run.join("best"));

    let catalogue = scenes::Catalogue::load(
        &data.path().join("models"),
        &scenes::catalogue::CatalogueOptions::default(),
    )
    .unwrap();
    let card_objects = catalogue_objects(&catalogue, None);
    assert_eq!(
        card_objects.iter().map(|o| o.obj_id).collect::<Vec<_>>(),
        objects
    );
    let card = ModelCard::new(
        PoseNetConfig::cpu(100, objects.len()),
        None,
        card_objects.clone(),
        Provenance {
            source: "random-init".into(),
            ..Default::default()
        },
    );
    let weights = out.path().join("weights");
    Weights::random(card.clone(), 3, &device)
        .save(&weights)
        .unwrap();

    // A card whose classes are in another order is refused and left as it was.
    let mut reversed = card.clone();
    reversed.objects.reverse();
    for (k, o) in reversed.objects.iter_mut().enumerate() {
        o.class_index = k;
    }
    let other = out.path().join("other");
    Weights::random(reversed, 3, &device).save(&other).unwrap();
    let before = std::fs::read(other.join("card.json")).unwrap();
    let err = export_into(&summary.best_dir, &other)
        .unwrap_err()
        .to_string();
    assert!(err.contains("objects"), "{err}");
    assert_eq!(std::fs::read(other.join("card.json")).unwrap(), before);
    assert!(!other.join(SEGMENTATION_FILE).exists());

    export_into(&summary.best_dir, &weights).unwrap();
    let loaded = Weights::load(&weights, &device).unwrap();
    // The network resizes frames as its training did.
    assert_eq!(
        loaded.card.segmentation,
        Some(config.segnet.clone().with_input_scale(0.5))
    );
    assert_eq!(loaded.segmentation_scale(), 0.5);
    assert!(loaded.card.provenance.training.contains_key("segmentation"));
    assert!(loaded.segmentation.is_some());
    assert_eq!(
        read_safetensors(&weights.join(SEGMENTATION_FILE)).unwrap(),
        read_safetensors(&summary.best_dir.join(SEGMENTATION_FILE)).unwrap()
    );
}

#[test]
fn presets_carry_densefusions_numbers() {
    let df = SegTrainingConfig::densefusion(21);
    assert_eq!(df.segnet, SegNetConfig::densefusion(22));
    assert_eq!(df.segnet.width, 64);
    assert_eq!(df.learning_rate, 1e-4);
    assert_eq!(df.adam_epsilon, 1e-8);
    assert_eq!(df.batch_size, 3);
    assert_eq!(df.samples_per_epoch, Some(5000));
    assert_eq!(df.val_samples, Some(1000));
    assert_eq!(df.epochs, 600);
    assert_eq!(df.image_scale, 1.0);
    assert!(df.augment.flips);
    let quick = SegTrainingConfig::preset("quick", 13).unwrap();
    assert_eq!(quick.segnet, SegNetConfig::cpu(14));
    assert!(quick.image_scale < 1.0);
    assert!(SegTrainingConfig::preset("other", 13).is_err());
    for c in [&df, &quick] {
        c.validate(Path::new("config.json"), c.segnet.num_classes - 1)
            .unwrap();
        // config.json round trip: what --resume reads back is what was written.
        let json = serde_json::to_string(c).unwrap();
        assert_eq!(
            &serde_json::from_str::<SegTrainingConfig>(&json).unwrap(),
            c
        );
    }
    // Batches of 6: 1.2x the frames a second of DenseFusion's 3 on the CPU.
    assert_eq!(quick.batch_size, 6);
    // The CPU preset trains on crops a quarter of a half-size 640x480 frame; DenseFusion on
    // whole frames.
    assert_eq!(quick.train_crop, Some([160, 128]));
    assert_eq!(quick.learning_rate, 1e-3);
    assert_eq!(df.train_crop, None);
    // The CPU preset's rate falls along the cosine; DenseFusion's is constant.
    assert!(quick.cosine_decay && !df.cosine_decay);
    // A scale outside (0, 4] is refused, naming the field.
    let err = quick
        .clone()
        .with_image_scale(0.0)
        .validate(Path::new("config.json"), 13)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("image_scale") && err.contains("(0, 4]"),
        "{err}"
    );
    // A config.json written before the SegNet had an input scale reads with scale 1.
    let mut old = serde_json::to_value(&quick).unwrap();
    old["segnet"].as_object_mut().unwrap().remove("input_scale");
    assert!(serde_json::from_value::<SegTrainingConfig>(old.clone()).is_err());
    SegTrainingConfig::upgrade_json(&mut old);
    assert_eq!(
        serde_json::from_value::<SegTrainingConfig>(old).unwrap(),
        quick
    );
    // DenseFusion jitters its segmentation frames; the CPU preset does not.
    assert!(df.augment.color_jitter && !quick.augment.color_jitter);
}

/// The cosine decay starts at the rate, halves it midway, ends at 0 and never goes past; off,
/// the rate is constant.
#[test]
fn the_cosine_decay_runs_from_the_rate_to_zero() {
    let c = SegTrainingConfig::quick(3)
        .with_learning_rate(1e-3)
        .with_cosine_decay(true);
    assert_eq!(c.learning_rate_at(0, 100), 1e-3);
    assert!((c.learning_rate_at(50, 100) - 5e-4).abs() < 1e-15);
    assert!((c.learning_rate_at(25, 100) - 1e-3 * (0.5 + 0.5 * 0.5f64.sqrt())).abs() < 1e-15);
    assert!(c.learning_rate_at(100, 100).abs() < 1e-15);
    assert!(c.learning_rate_at(150, 100).abs() < 1e-15);
    let constant = c.clone().with_cosine_decay(false);
    assert_eq!(constant.learning_rate_at(50, 100), 1e-3);
    // An older config.json decays nothing.
    let mut old = serde_json::to_value(&c).unwrap();
    old.as_object_mut().unwrap().remove("cosine_decay");
    SegTrainingConfig::upgrade_json(&mut old);
    assert!(
        !serde_json::from_value::<SegTrainingConfig>(old)
            .unwrap()
            .cosine_decay
    );
}

/// A training crop must be positive and a multiple of 32 on both sides; a config written before
/// crops existed trains on whole frames.
#[test]
fn training_crops_are_checked_and_older_configs_take_whole_frames() {
    let quick = SegTrainingConfig::quick(3);
    for good in [[32, 32], [160, 128]] {
        quick
            .clone()
            .with_train_crop(Some(good))
            .validate(Path::new("config.json"), 3)
            .unwrap();
    }
    for bad in [[0, 128], [160, 0], [100, 128], [160, 120]] {
        let err = quick
            .clone()
            .with_train_crop(Some(bad))
            .validate(Path::new("config.json"), 3)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("train_crop") && err.contains("multiples of 32"),
            "{bad:?}: {err}"
        );
    }
    let cropped = quick.clone().with_train_crop(Some([160, 128]));
    let mut old = serde_json::to_value(&cropped).unwrap();
    old.as_object_mut().unwrap().remove("train_crop");
    let read = serde_json::from_value::<SegTrainingConfig>(old.clone()).unwrap();
    SegTrainingConfig::upgrade_json(&mut old);
    let upgraded = serde_json::from_value::<SegTrainingConfig>(old).unwrap();
    for c in [read, upgraded] {
        assert_eq!(c.train_crop, None);
        assert_eq!(c, quick.clone().with_train_crop(None));
    }
}
