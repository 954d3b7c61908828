//! `pam-train bench`: the cost of one estimator training sample (forward, ADD loss, backward,
//! and the Adam step amortised over its `accumulation` samples) through [`PoseTrainer`], for
//! the base network and PAM (r = 16), on seeded synthetic samples. The weights and the data do
//! not change the cost, so no dataset is needed; the figure is what `pam-train pose` pays per
//! sample once the sample is prepared (sample preparation runs on the loader's threads).
//!
//! The timed figure is the trainer's own [`PoseTrainer::train_sample`], unchanged. The optional
//! split (forward / loss / backward / Adam) comes from a second, instrumented copy of the same
//! steps outside the trainer, since the trainer cannot be timed from inside; its sum is a
//! cross-check of the trainer's figure, not the figure itself.
//!
//! - `config`: what to measure ([`TrainBenchConfig`], [`PamVariant`]).
//! - `synthetic`: the seeded samples ([`synthetic_sample`]).
//! - `timing`: the measurements ([`run_train_bench`]).
//! - `report`: the results and their tables ([`TrainBenchReport`]).
//!
//! [`PoseTrainer`]: crate::pose::PoseTrainer
//! [`PoseTrainer::train_sample`]: crate::pose::PoseTrainer::train_sample

mod config;
mod report;
mod synthetic;
mod timing;

pub use config::{PamVariant, TrainBenchConfig, bench_accumulation, bench_training_config};
pub use report::{SplitTimes, TrainBenchReport, TrainBenchRow};
#[cfg(test)]
pub(crate) use synthetic::synthetic_batch;
pub use synthetic::synthetic_sample;
pub use timing::run_train_bench;
