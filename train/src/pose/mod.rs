//! Training the estimator and the refiner: the config and its presets ([`config`]), the
//! per-sample steps ([`trainer`], one unit of work in `steps`, the copies of a data-parallel
//! run on other devices in `replicas`), the run around them ([`run`]) and several seeds of one run
//! with the best kept ([`best_seed`]).

pub mod best_seed;
pub mod config;
mod replicas;
pub mod run;
pub(crate) mod steps;
pub mod trainer;

pub use config::{PRESETS, PoseTrainingConfig};
pub use run::{PoseRunData, PoseRunSummary, run_pose_training};
pub use trainer::PoseTrainer;
