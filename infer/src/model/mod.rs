//! The networks: DenseFusion's estimator and refiner with Point-wise Attention Modules.
//!
//! One code path for every burn backend. Point features are channels-first `[B, C, N]` as in
//! DenseFusion; distances are in metres.

pub mod classify;
pub mod conv;
pub mod fusion;
pub mod layers;
pub mod pam;
pub mod posenet;
pub mod psp;
pub mod refiner;
pub mod resize;
pub mod resnet;
pub mod segnet;
pub mod sites;

pub use fusion::FusionConfig;
pub use layers::dropout_stream;
pub use pam::{PamConfig, PamPaths};
pub use posenet::{PoseNet, PoseNetConfig, PoseOutput};
pub use psp::EncoderConfig;
pub use refiner::{PoseRefineNet, PoseRefineNetConfig};
pub use sites::PamSite;
