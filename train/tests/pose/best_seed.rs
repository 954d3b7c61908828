//! `pam-train pose --seeds`: one process per seed side by side, the seed that validates best
//! copied to `OUT/best/`, a second start refused without `--resume` and continued with it.

use std::path::Path;
use std::process::{Command, Output};

use pam_infer::model::PoseNetConfig;
use pam_train::data::SampleOptions;
use pam_train::pose::PoseTrainingConfig;
use pam_train::pose::best_seed::{RESTARTS_FILE, RestartsSummary};
use scenes::catalogue::{Catalogue, CatalogueOptions};

fn pose(data: &Path, config: &Path, out: &Path, seeds: &str, extra: &[&str]) -> Output {
    let split = data.join("train_pbr");
    Command::new(env!("CARGO_BIN_EXE_pam-train"))
        .arg("pose")
        .arg("--data")
        .arg(&split)
        .arg("--val")
        .arg(&split)
        .arg("--config")
        .arg(config)
        .arg("--out")
        .arg(out)
        .args(["--seeds", seeds])
        .args(extra)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap()
}

fn estimator(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("best/estimator.safetensors")).unwrap()
}

fn summary(out: &Path) -> RestartsSummary {
    serde_json::from_slice(&std::fs::read(out.join(RESTARTS_FILE)).unwrap()).unwrap()
}

#[test]
fn the_seed_that_validates_best_is_kept_and_a_rerun_resumes() {
    let data = tempfile::tempdir().unwrap();
    super::render(data.path(), 1, 2, 11);
    let runs = tempfile::tempdir().unwrap();
    let options = SampleOptions {
        num_points: 50,
        num_model_points: 50,
        crop_scale: 0.4,
        ..SampleOptions::ycb().without_augmentation()
    };
    let catalogue = Catalogue::load(data.path(), &CatalogueOptions::default()).unwrap();
    let estimator_config = PoseNetConfig::cpu(50, catalogue.ids().len());
    let refiner = estimator_config.matching_refiner();
    let config = PoseTrainingConfig::new("tiny".into(), estimator_config, refiner, options)
        .with_epochs(1)
        .with_max_samples_per_epoch(Some(3))
        .with_max_val_samples(Some(3))
        .with_train_refiner(false);
    let config_path = runs.path().join("tiny.json");
    std::fs::write(&config_path, serde_json::to_vec(&config).unwrap()).unwrap();
    let out = runs.path().join("restarts");

    let first = pose(data.path(), &config_path, &out, "3,4", &[]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let s = summary(&out);
    assert_eq!(s.seeds.iter().map(|r| r.seed).collect::<Vec<_>>(), [3, 4]);
    let lowest = s
        .seeds
        .iter()
        .min_by(|a, b| a.val_distance_m.total_cmp(&b.val_distance_m))
        .unwrap();
    assert_eq!(s.chosen_seed, lowest.seed);
    let (three, four) = (
        estimator(&out.join("seed-3")),
        estimator(&out.join("seed-4")),
    );
    assert_ne!(three, four, "two seeds trained the same weights");
    let chosen = if s.chosen_seed == 3 { &three } else { &four };
    assert_eq!(&estimator(&out), chosen);

    let again = pose(data.path(), &config_path, &out, "3,4", &[]);
    assert!(!again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(err.contains("--resume") && err.contains("seed-3"), "{err}");
    assert_eq!(&estimator(&out), chosen, "a refused start changed best/");
    // A new seed listed before a taken one: refused before anything starts.
    let mixed = pose(data.path(), &config_path, &out, "5,3", &[]);
    assert!(!mixed.status.success());
    assert!(
        !out.join("seed-5").exists(),
        "seed 5 started although seed 3's folder was taken"
    );

    let resumed = pose(
        data.path(),
        &config_path,
        &out,
        "3,4",
        &["--resume", "--epochs", "2"],
    );
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert!(summary(&out).seeds.iter().all(|r| r.epochs == 2));
}

#[test]
fn zero_training_samples_is_refused_before_anything_is_written() {
    let data = tempfile::tempdir().unwrap();
    super::render(data.path(), 1, 1, 11);
    let split = data.path().join("train_pbr");
    let out = data.path().join("run");
    let refused = Command::new(env!("CARGO_BIN_EXE_pam-train"))
        .arg("pose")
        .arg("--data")
        .arg(&split)
        .arg("--val")
        .arg(&split)
        .args(["--max-samples", "0"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && err.contains("--max-samples"),
        "{err}"
    );
    assert!(!out.exists(), "a refused run left {}", out.display());
}
