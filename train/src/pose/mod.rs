//! Training the estimator and the refiner: the config and its presets ([`config`]), the
//! per-sample steps ([`trainer`]) and the run around them ([`run`]).

pub mod config;
pub mod run;
pub mod trainer;

pub use config::{PRESETS, PoseTrainingConfig};
pub use run::{PoseRunData, PoseRunSummary, run_pose_training};
pub use trainer::PoseTrainer;
