//! The training config of a new run: the preset or `--config` file, with the command line's
//! overrides applied and checked against the objects trained.

use pam_infer::model::PamConfig;
use pam_train::pose::{PRESETS, PoseTrainingConfig};
use pam_train::{Result, TrainError};

use super::args::PoseArgs;

pub(super) fn config_for(args: &PoseArgs, num_objects: usize) -> Result<PoseTrainingConfig> {
    let mut config = match &args.config {
        Some(path) => scenes::io::read_json_upgraded(path, PoseTrainingConfig::upgrade_json)?,
        None => PoseTrainingConfig::preset(&args.preset, num_objects).ok_or_else(|| {
            TrainError::Invalid(format!(
                "--preset {}: expected one of {}",
                args.preset,
                PRESETS.join(", ")
            ))
        })?,
    };
    if let Some(e) = args.run.epochs {
        config.epochs = e;
    }
    if args.max_samples.is_some() {
        config.max_samples_per_epoch = args.max_samples;
    }
    if args.max_val.is_some() {
        config.max_val_samples = args.max_val;
    }
    if let Some(s) = args.run.seed {
        config.seed = s;
    }
    if let Some(b) = args.batch_size {
        config.batch_size = b;
    }
    if args.no_pam {
        config = config.without_pam();
    }
    if args.reduction.is_some() || args.paths.is_some() {
        let pam = PamConfig {
            reduction: args.reduction.unwrap_or(config.estimator.pam.reduction),
            paths: args.paths.unwrap_or(config.estimator.pam.paths),
            ..config.estimator.pam.clone()
        };
        config.estimator.pam = pam.clone();
        config.refiner.pam = pam;
    }
    if config.estimator.num_objects != num_objects {
        return Err(TrainError::Config {
            file: args.config.clone().unwrap_or_else(|| "preset".into()),
            field: "estimator.num_objects".into(),
            message: format!(
                "{}, but {num_objects} objects are trained",
                config.estimator.num_objects
            ),
        });
    }
    Ok(config)
}
