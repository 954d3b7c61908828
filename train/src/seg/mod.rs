//! Training DenseFusion's vanilla SegNet (`vanilla_segmentation/`): the per-pixel object
//! segmentation whose masks start the pose pipeline when no masks are given.
//!
//! - [`config`]: the run's settings and the `densefusion` / `quick` presets;
//! - [`labels`]: per-pixel class labels from a frame's visible masks;
//! - [`data`]: frames, samples, augmentation, epoch order, input tensors;
//! - [`loss`]: mean per-pixel cross-entropy;
//! - the confusion matrix, pixel accuracy and IoU are [`crate::scores`];
//! - [`trainer`]: the network and its optimiser, steps, validation, checkpoints;
//! - [`run`]: the whole run (epochs, metrics, resume, best network);
//! - [`export`]: `best/` and merging it into a pam-infer weights folder;
//! - [`summary`]: the run's report.
//!
//! Images go into the network as pam-infer's segmentation feeds them
//! ([`pam_infer::segmentation::segnet_input`]: ImageNet normalisation on 0-255 values, padding
//! to multiples of 32); the loss and scores cover the unpadded pixels only.

pub mod balance;
pub mod config;
pub mod data;
pub mod labels;
pub mod loss;
pub mod run;
pub mod summary;
pub mod trainer;
pub mod weights_folder;

pub use config::{SegAugmentConfig, SegTrainingConfig};
pub use labels::{ClassMap, label_map};
pub use run::{run_seg_training, run_seg_training_on};
pub use summary::{SegEpochMetrics, SegRunSummary};
pub use trainer::SegTrainer;
pub use weights_folder::{SegExport, export_into};
