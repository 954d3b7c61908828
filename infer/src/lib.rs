//! `pam-infer`: the PAM pose network and the fixed-weight inference pipeline.
//!
//! What it is for: deployed 6D pose estimation from RGB-D frames.
//! - the network definitions (DenseFusion's dilated ResNet18 + PSP decoder, point fusion,
//!   per-point rotation / translation / confidence heads, the iterative refiner) with the
//!   Point-wise Attention Module (PAM) inserted where a config says, one code path for every
//!   burn backend (flex by default, ndarray and wgpu behind features);
//! - weights: native burn records with a model card, and DenseFusion's own PyTorch checkpoints;
//! - the pipeline: segmentation or given masks -> DenseFusion crop -> sampled points ->
//!   estimator -> refinement, returning poses in millimetres;
//! - the pose metrics (ADD, ADD-S, the LineMod and YCB-Video protocols).
//!
//! What it is not for: training (the `train` crate drives these networks with autodiff;
//! only the flex convolution kernels of [`kernels`] have a training half, behind the
//! `autodiff` feature, because the forward routes to them), rendering or dataset formats
//! (`render`, `scenes`).
//!
//! Units: millimetres at the API and in files (BOP convention), metres inside the network
//! (DenseFusion convention).

pub mod backend;
pub mod batch;
pub mod bench;
pub mod device_rng;
pub mod error;
pub mod eval;
pub mod eval_report;
pub mod kernels;
pub mod metrics;
pub mod model;
pub mod overlay;
pub mod params;
pub mod pipeline;
pub mod poses;
pub mod seg_eval;
pub mod segmentation;
pub mod weights;

pub use error::{InferError, Result};
