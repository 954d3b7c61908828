//! A tiny PointNet learns three synthetic shapes (sphere, cube, cylinder) in a few dozen steps.

use burn::prelude::*;
use pam_train::classify::data::{AugmentAt, epoch_order, load_batch, train_batches};
use pam_train::classify::{ClassifyAugmentConfig, ClassifyTrainer, SyntheticShapes};
use pam_train::scores::StepStats;

use crate::common::{lock_device_rng, tiny_pointnet};

#[test]
fn pointnet_learns_three_shapes_past_90_percent() {
    let _turn = lock_device_rng();
    // 3 classes x 8 clouds x 64 points, batches of 8, PointNet's rotation and jitter.
    let config = tiny_pointnet(1e-3)
        .with_batch_size(8)
        .with_augment(ClassifyAugmentConfig::pointnet());
    let train = SyntheticShapes {
        per_class: 8,
        points: 64,
        seed: 1,
    }
    .build();
    let device = Device::flex();
    let mut trainer = ClassifyTrainer::new(&config, 3, &device);
    let before = trainer.evaluate(&train).unwrap();
    let mut steps = 0;
    let mut epochs = Vec::new();
    for epoch in 1..=12 {
        let order = epoch_order(train.clouds.len(), 0, epoch);
        let mut stats = StepStats::default();
        for (b, ids) in train_batches(&order, config.batch_size).enumerate() {
            let at = AugmentAt {
                config: &config.augment,
                seed: 0,
                epoch,
                batch: b,
            };
            let batch = load_batch(&train, ids, config.points, Some(at)).unwrap();
            stats.add(trainer.step(&batch, 1e-3));
            steps += 1;
        }
        assert!(stats.mean_loss().is_finite());
        epochs.push(stats);
    }
    assert_eq!(steps, 36);
    // Training accuracy as the originals report it: the steps' own predictions (BatchNorm on
    // batch statistics, dropout on, augmented clouds), over the last two epochs.
    let mut last = epochs[10];
    last.add(epochs[11]);
    let early = epochs[0].accuracy();
    assert!(
        last.accuracy() > 0.9,
        "training accuracy {} after {steps} steps (first epoch {early})",
        last.accuracy()
    );
    // In inference mode (BatchNorm on running statistics that trail the moving weights) the
    // network is better than chance and than at the start.
    let after = trainer.evaluate(&train).unwrap();
    let acc = after.confusion.overall_accuracy().unwrap();
    assert!(
        acc > 0.5,
        "inference-mode accuracy {acc}: {:?}",
        after.confusion
    );
    assert!(
        after.mean_ce() < before.mean_ce(),
        "{} vs {}",
        after.mean_ce(),
        before.mean_ce()
    );
}
