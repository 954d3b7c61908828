//! Weights: native folders (model card + safetensors) and DenseFusion's PyTorch checkpoints.

pub mod card;
pub mod densefusion;
pub mod named;
pub mod native;

pub use card::{CardObject, ModelCard, Provenance};
pub use native::Weights;
