//! Rigid transforms, quaternions and the pinhole camera.
//!
//! Conventions (those of BOP and DenseFusion): a model point `m` maps to the camera frame as
//! `R m + t`; the camera frame is OpenCV's (x right, y down, z forward); quaternions are scalar
//! first, `(w, x, y, z)`; pixel centres sit at integer pixel coordinates.

mod intrinsics;
mod pose;
mod quaternion;

pub use intrinsics::Intrinsics;
pub use pose::Pose;
pub use quaternion::Quaternion;
