//! Whole runs on the synthetic set: two epochs in one go and one epoch then a resume give the
//! same network and metrics, bit for bit; the run folder holds what it promises.

use std::path::Path;

use burn::prelude::*;
use pam_train::classify::run::{BEST_DIR, CLASSIFIER_CARD_FILE, ClassifierCard};
use pam_train::classify::trainer::CLASSIFIER_FILE;
use pam_train::classify::{
    ClassifyAugmentConfig, ClassifyTrainingConfig, SyntheticShapes, run_classify_training,
};

use crate::common::{lock_device_rng, tiny_pointnet};

fn tiny_run(epochs: usize) -> ClassifyTrainingConfig {
    // PointNet's augmentation and DGCNN's label smoothing, so that every random stream and the
    // smoothed loss take part; a schedule that changes between the epochs.
    tiny_pointnet(1e-3)
        .with_augment(ClassifyAugmentConfig::pointnet().with_shift(0.1))
        .with_label_smoothing(0.1)
        .with_schedule(pam_train::classify::LrSchedule::Step {
            every_epochs: 1,
            factor: 0.5,
            floor: 0.0,
        })
        .with_epochs(epochs)
        .with_seed(17)
}

fn checkpoint_net(run: &Path, epoch: usize) -> Vec<u8> {
    std::fs::read(
        run.join(format!("checkpoints/epoch-{epoch:04}"))
            .join(CLASSIFIER_FILE),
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
    // 3 classes x 3 clouds: batches of 4 leave one cloud out each epoch.
    let train = SyntheticShapes {
        per_class: 3,
        points: 64,
        seed: 2,
    }
    .build();
    let test = SyntheticShapes {
        per_class: 1,
        points: 64,
        seed: 3,
    }
    .build();
    let device = Device::flex();
    let runs = tempfile::tempdir().unwrap();
    let (a, b) = (runs.path().join("a"), runs.path().join("b"));

    let whole = run_classify_training(&tiny_run(2), &train, &test, &a, false, &device).unwrap();
    let part = run_classify_training(&tiny_run(1), &train, &test, &b, false, &device).unwrap();
    assert_eq!(part.epochs.len(), 1);
    // A different config cannot resume the run; only the epochs may grow.
    let err = run_classify_training(
        &tiny_run(2).with_batch_size(3),
        &train,
        &test,
        &b,
        true,
        &device,
    )
    .unwrap_err();
    assert!(err.to_string().contains("batch_size"), "{err}");
    let resumed = run_classify_training(&tiny_run(2), &train, &test, &b, true, &device).unwrap();

    assert!(
        checkpoint_net(&a, 1) != checkpoint_net(&a, 2),
        "epoch 2 changed nothing"
    );
    assert!(
        checkpoint_net(&a, 2) == checkpoint_net(&b, 2),
        "the resumed run's network differs from the uninterrupted run's"
    );
    // (The optimiser files are not compared byte for byte: burn writes a record's tensors in
    // its hash map's order. Epoch 2's network depends on the Adam moments of epoch 1, so equal
    // networks show that the resumed state was the saved one.)
    assert_eq!(resumed.epochs.len(), 2);
    for (x, y) in whole.epochs.iter().zip(&resumed.epochs) {
        assert_eq!(x.epoch, y.epoch);
        assert_eq!(x.learning_rate, y.learning_rate);
        assert_eq!(x.train_loss, y.train_loss);
        assert_eq!(x.train_accuracy, y.train_accuracy);
        assert_eq!(x.test_ce, y.test_ce);
        assert_eq!(x.test_overall_accuracy, y.test_overall_accuracy);
        assert_eq!(x.best, y.best);
        assert_eq!(x.clouds, 8, "the partial batch is dropped");
    }
    assert_eq!(whole.epochs[1].learning_rate, 5e-4);
    assert_eq!(whole.best_epoch, resumed.best_epoch);
    for run in [&a, &b] {
        let epochs: Vec<u64> = metric_lines(run)
            .iter()
            .map(|m| m["epoch"].as_u64().unwrap())
            .collect();
        assert_eq!(epochs, vec![1, 2]);
    }
    // best/ holds the best epoch's network and a card that says what it is.
    let best = whole.best_epoch.unwrap();
    let card: ClassifierCard = serde_json::from_slice(
        &std::fs::read(a.join(BEST_DIR).join(CLASSIFIER_CARD_FILE)).unwrap(),
    )
    .unwrap();
    assert_eq!(card.epoch, best);
    assert_eq!(card.class_names, vec!["sphere", "cube", "cylinder"]);
    assert_eq!(card.points, 64);
    assert!(
        std::fs::read(a.join(BEST_DIR).join(CLASSIFIER_FILE)).unwrap() == checkpoint_net(&a, best)
    );
    // A finished run folder is not overwritten by a new run.
    assert!(run_classify_training(&tiny_run(2), &train, &test, &a, false, &device).is_err());
}
