//! The inference pipeline, from an RGB-D frame to the network's inputs and on to poses.
//!
//! Input side (DenseFusion's preprocessing, reproduced exactly so that its released weights
//! work): [`frame`] holds the frame and the per-object hint, [`crop`] the border-list crop,
//! [`points`] the sampled pixels and their cloud in metres, [`normalise`] the colour crop.
//! [`outcome`] says why an object got no pose.

pub mod crop;
pub mod estimate;
pub mod frame;
pub mod normalise;
pub mod outcome;
pub mod points;

pub use crop::{PixelBox, densefusion_crop};
pub use estimate::{Estimated, EstimatorOptions, ObjectEstimate, ObjectRequest, PoseEstimator};
pub use frame::{ObjectHint, RgbdFrame};
pub use normalise::normalised_crop;
pub use outcome::NotEstimated;
pub use points::{PointSample, sample_points};
