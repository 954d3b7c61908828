//! Training the estimator and the refiner: the config and its presets ([`config`]), the
//! per-sample steps ([`trainer`]), the run around them ([`run`]) and several seeds of one run
//! with the best kept ([`restarts`]).

pub mod config;
pub mod restarts;
pub mod run;
pub mod trainer;

pub use config::{PRESETS, PoseTrainingConfig};
pub use run::{PoseRunData, PoseRunSummary, run_pose_training};
pub use trainer::PoseTrainer;
