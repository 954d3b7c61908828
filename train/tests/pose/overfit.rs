//! A few hundred steps on one sample bring its distance far below where it started and below
//! 5 mm: the loss, its gradients, the optimiser and the networks work together.

use std::sync::Arc;

use burn::prelude::*;
use pam_infer::model::PoseNetConfig;
use pam_train::data::{BopSource, FrameSource, ObjectTable, SampleOptions, sample};
use pam_train::pose::{PoseTrainer, PoseTrainingConfig};
use scenes::catalogue::{Catalogue, CatalogueOptions};

#[test]
fn one_sample_overfits_below_5_mm() {
    let _serial = pam_infer::device_rng::lock();
    let dir = tempfile::tempdir().unwrap();
    super::render(dir.path(), 1, 1, 5);
    let catalogue = Catalogue::load(dir.path(), &CatalogueOptions::default()).unwrap();
    let source = Arc::new(BopSource::open(&dir.path().join("train_pbr")).unwrap());
    let frame = source.frame(0).unwrap();
    // The instance with the most visible pixels.
    let instance = (0..frame.objects.len())
        .max_by_key(|&i| {
            frame.objects[i]
                .mask_visib
                .pixels()
                .filter(|p| p.0[0] > 0)
                .count()
        })
        .unwrap();
    let obj_id = frame.objects[instance].obj_id;
    let table = ObjectTable::from_catalogue(&catalogue, &[obj_id], 1024, 0).unwrap();
    let options = SampleOptions {
        num_points: 100,
        num_model_points: 100,
        crop_scale: 0.4,
        ..SampleOptions::ycb().without_augmentation()
    };
    let s = sample(&frame, instance, &table, &options, 3).unwrap();

    let estimator = PoseNetConfig::cpu(100, 1);
    let refiner = estimator.matching_refiner();
    let config = PoseTrainingConfig::new("test".into(), estimator, refiner, options)
        // At 1e-3 the distance bounced between 10 and 80 mm (batch one, dropout on), and
        // whether it was below 5 mm at step 500 changed with the convolutions' order of
        // summation. At 3e-4 it falls steadily: seeds 1 to 4 get there in 250 to 400 steps.
        .with_learning_rate(3e-4)
        .with_train_refiner(false)
        .with_accumulation(1)
        .with_seed(1);
    let mut trainer = PoseTrainer::new(config, Device::flex().autodiff()).unwrap();
    let before = trainer.validate_sample(&s);
    let mut after = before;
    let mut steps = 0;
    // DenseFusion's schedule decides the decay (lr x 0.3 below 16 mm), as in a real run.
    while steps < 800 && after >= 0.005 {
        for _ in 0..50 {
            trainer.train_sample(&s);
        }
        steps += 50;
        after = trainer.validate_sample(&s);
        trainer.observe(after, steps / 50);
        eprintln!("{steps} steps: {:.1} mm", after * 1000.0);
    }
    assert!(
        after < 0.005 && after < before / 10.0,
        "distance {:.1} mm before, {:.1} mm after {steps} steps",
        before * 1000.0,
        after * 1000.0
    );
}
