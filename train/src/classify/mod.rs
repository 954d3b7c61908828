//! Training the ModelNet40 classifiers of the PAM paper (Song, Lee and Kim 2020): PointNet and
//! DGCNN, each with or without PAMs, as pam-infer defines them ([`pam_infer::model::classify`]).
//!
//! - [`config`]: the run's settings and the `pointnet` / `dgcnn` presets (and `quick`);
//! - [`data`]: where clouds come from ([`ClassSamples`]), epoch order, batches, augmentation;
//! - [`cloudset`]: those clouds from a `scenes` set (ModelNet40 meshes or resampled files);
//! - [`synthetic`]: a three-shape set for smoke runs, tests and the benchmark;
//! - [`loss`]: cross-entropy with DGCNN's label smoothing;
//! - the confusion counts and accuracies are [`crate::scores`];
//! - [`trainer`]: the network and its optimiser, steps, evaluation, checkpoints;
//! - [`run`]: the whole run (epochs, metrics, resume, best network);
//! - [`summary`]: the run's report;
//! - [`bench`]: milliseconds per batch, forward and training, of the four networks.
//!
//! ModelNet40 has a train and a test split only; the runs score the test split every epoch and
//! keep the best test epoch, as PointNet's and DGCNN's scripts report it (see [`run`]).

pub mod bench;
pub mod cloudset;
pub mod config;
pub mod data;
pub mod loss;
pub mod run;
pub mod summary;
pub mod synthetic;
pub mod trainer;

pub use bench::{ClassifyBenchConfig, ClassifyBenchReport, ClassifyBenchRow, run_classify_bench};
pub use cloudset::CloudSetSplit;
pub use config::{
    ClassifierKind, ClassifyAugmentConfig, ClassifyTrainingConfig, LrSchedule, OptimizerConfig,
};
pub use data::{ClassSamples, CloudBatch, InMemoryClouds};
pub use run::{ClassifierCard, run_classify_training};
pub use summary::{ClassifyEpochMetrics, ClassifyRunSummary};
pub use synthetic::SyntheticShapes;
pub use trainer::ClassifyTrainer;
