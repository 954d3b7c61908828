//! `pam-train`: fitting the PAM pose network, its refiner and the segmentation decoder.
//!
//! What it is for: offline training jobs, from a BOP dataset (rendered by `pam-render` or
//! real), YCB-Video's native layout, DenseFusion's `Linemod_preprocessed` layout or frames
//! rendered on the fly, to a weights folder that `pam-infer` loads as it is. The networks are
//! `pam-infer`'s (one definition for training and inference); this crate adds the data
//! pipeline, the DenseFusion losses, the schedule and the runs (checkpoints, resume, metrics).
//!
//! What it is not for: deployed inference (`pam-infer`), rendering (`pam-render`).
//!
//! Units: millimetres in files and in `scenes` types, metres inside the networks and losses.

pub mod ablation;
pub mod bench;
pub mod bop_export;
pub mod classify;
pub mod curves;
pub mod data;
pub mod error;
pub mod learner;
pub mod loss;
pub mod optim;
pub mod optim_state;
pub mod param_ids;
pub mod pose;
mod progress;
pub mod quickstart;
pub mod run_dir;
pub mod schedule;
pub mod scores;
pub mod seg;
#[cfg(all(test, feature = "wgpu"))]
mod wgpu_tests;

pub use error::{Result, TrainError};
