//! Weights: native files with a model card, and DenseFusion's PyTorch checkpoints.

pub mod densefusion;
pub mod named;
