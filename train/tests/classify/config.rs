//! Presets match the originals' numbers, configs round-trip through JSON, and a bad field is
//! named with its file.

use pam_infer::model::classify::ClassifierConfig;
use pam_train::TrainError;
use pam_train::classify::{ClassifierKind, ClassifyTrainingConfig, LrSchedule, OptimizerConfig};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn pointnets_rate_drops_by_0_7_every_20_epochs_to_1e_5() {
    let c = ClassifyTrainingConfig::pointnet(40, false);
    assert_eq!(c.batch_size, 32);
    assert_eq!(c.points, 1024);
    assert_eq!(c.epochs, 250);
    assert!(
        matches!(c.optimizer, OptimizerConfig::Adam { learning_rate, .. } if learning_rate == 1e-3)
    );
    assert!(close(c.learning_rate(1), 1e-3));
    assert!(close(c.learning_rate(20), 1e-3));
    assert!(close(c.learning_rate(21), 7e-4));
    assert!(close(c.learning_rate(41), 4.9e-4));
    // 0.7^12 * 1e-3 = 1.38e-5, 0.7^13 * 1e-3 = 9.7e-6 -> the floor.
    assert!(close(c.learning_rate(241), 1.384_128_720_1e-5));
    assert!(close(c.learning_rate(250), 1.384_128_720_1e-5));
    assert!(close(c.clone().with_epochs(400).learning_rate(261), 1e-5));
    assert!(c.augment.rotate_up && c.augment.jitter_sigma == 0.01 && c.augment.jitter_clip == 0.05);
    assert_eq!(c.label_smoothing, 0.0);
    let ClassifierConfig::PointNet(net) = &c.classifier else {
        panic!("a PointNet")
    };
    assert!(net.sites.is_empty() && net.feature_transform && net.num_classes == 40);
    let ClassifierConfig::PointNet(pam) = ClassifyTrainingConfig::pointnet(40, true).classifier
    else {
        panic!("a PointNet")
    };
    assert_eq!(pam.sites.len(), 3);
}

#[test]
fn dgcnns_rate_follows_the_cosine_from_0_1_to_1e_3() {
    let c = ClassifyTrainingConfig::dgcnn(40, true);
    assert!(matches!(
        c.optimizer,
        OptimizerConfig::Sgd { learning_rate, momentum, dampening, weight_decay, nesterov: false }
            if learning_rate == 0.1 && momentum == 0.9 && dampening == 0.0 && weight_decay == 1e-4
    ));
    assert_eq!(c.label_smoothing, 0.2);
    assert!(close(c.learning_rate(1), 0.1));
    // Half way (t = 125 / 250): the mean of the two ends.
    assert!(close(c.learning_rate(126), (0.1 + 1e-3) / 2.0));
    // t = 1/4: 1e-3 + 0.099 (1 + cos(pi/4)) / 2.
    let quarter = 1e-3 + 0.099 * (1.0 + std::f64::consts::FRAC_1_SQRT_2) / 2.0;
    assert!(close(
        LrSchedule::Cosine { min_lr: 1e-3 }.learning_rate(0.1, 2, 4),
        quarter
    ));
    assert!(c.augment.shuffle_points && c.augment.shift == 0.2 && !c.augment.rotate_up);
    assert_eq!(c.augment.scale, Some([2.0 / 3.0, 1.5]));
    let ClassifierConfig::Dgcnn(net) = &c.classifier else {
        panic!("a DGCNN")
    };
    assert_eq!(net.sites.len(), 4);
}

#[test]
fn quick_shortens_the_run_and_keeps_the_rest() {
    let full = ClassifyTrainingConfig::pointnet(10, true);
    let quick =
        ClassifyTrainingConfig::preset(ClassifierKind::PointNet, "quick", true, 10).unwrap();
    assert_eq!((quick.epochs, quick.points), (12, 512));
    assert!(close(quick.learning_rate(5), 7e-4));
    assert_eq!(
        ClassifyTrainingConfig {
            epochs: 250,
            points: 1024,
            schedule: full.schedule.clone(),
            ..quick.clone()
        },
        full
    );
    assert!(ClassifyTrainingConfig::preset(ClassifierKind::Dgcnn, "fast", false, 10).is_err());
    assert!(ClassifierKind::parse("pointnet++").is_err());
}

#[test]
fn configs_round_trip_through_json() {
    for c in [
        ClassifyTrainingConfig::pointnet(40, true),
        ClassifyTrainingConfig::dgcnn(40, false).quick(),
    ] {
        let json = serde_json::to_string_pretty(&c).unwrap();
        let back: ClassifyTrainingConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c, "{json}");
    }
}

/// Writes `config` with `field` (a JSON pointer) replaced by `value`, loads it back, and
/// returns the error.
fn load_with(field: &str, value: serde_json::Value) -> TrainError {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.json");
    let mut json = serde_json::to_value(ClassifyTrainingConfig::dgcnn(5, true)).unwrap();
    *json.pointer_mut(field).unwrap() = value;
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    ClassifyTrainingConfig::load_checked(&path, 5).unwrap_err()
}

#[test]
fn a_bad_field_is_named_with_its_file() {
    for (pointer, value, field) in [
        (
            "/label_smoothing",
            serde_json::json!(1.5),
            "label_smoothing",
        ),
        ("/batch_size", serde_json::json!(1), "batch_size"),
        (
            "/optimizer/momentum",
            serde_json::json!(1.2),
            "optimizer.momentum",
        ),
        (
            "/schedule/min_lr",
            serde_json::json!(-1.0),
            "schedule.min_lr",
        ),
        ("/augment/up_axis", serde_json::json!(3), "augment.up_axis"),
        (
            "/augment/scale",
            serde_json::json!([1.5, 0.5]),
            "augment.scale",
        ),
        (
            "/classifier/Dgcnn/k",
            serde_json::json!(2000),
            "classifier.k",
        ),
        (
            "/classifier/Dgcnn/num_classes",
            serde_json::json!(40),
            "classifier.num_classes",
        ),
    ] {
        let err = load_with(pointer, value);
        match &err {
            TrainError::Config { file, field: f, .. } => {
                assert_eq!(f, field, "{err}");
                assert!(file.ends_with("bad.json"), "{err}");
            }
            other => panic!("{pointer}: expected a config error, got {other}"),
        }
        assert!(err.to_string().contains(field), "{err}");
    }
    // A value of the wrong type fails while reading, naming the file.
    let err = load_with("/epochs", serde_json::json!("many"));
    assert!(err.to_string().contains("bad.json"), "{err}");
}
