//! Segmentation training: labels, loss, IoU, sampling, a network that learns, and a run that
//! resumes exactly and exports into a pam-infer weights folder.

mod common;
mod data;
mod iou;
mod labels;
mod loss;
mod run;
#[path = "../../../scenes/tests/common/mod.rs"]
mod shared;
mod training;
