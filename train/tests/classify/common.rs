//! Helpers of the classification tests: the lock on burn's global generator and tiny configs.

use pam_infer::model::classify::{ClassifierConfig, PointNetConfig};
use pam_train::classify::{ClassifyTrainingConfig, LrSchedule, OptimizerConfig};

pub use pam_infer::device_rng::lock as lock_device_rng;

/// Plain PointNet on 3 classes, Adam at `lr`, constant rate.
pub fn tiny_pointnet(lr: f64) -> ClassifyTrainingConfig {
    ClassifyTrainingConfig::new(ClassifierConfig::PointNet(
        PointNetConfig::plain().with_num_classes(3),
    ))
    .with_optimizer(OptimizerConfig::Adam {
        learning_rate: lr,
        beta_1: 0.9,
        beta_2: 0.999,
        epsilon: 1e-8,
        weight_decay: 0.0,
    })
    .with_schedule(LrSchedule::Constant)
    .with_points(64)
    .with_batch_size(4)
}
