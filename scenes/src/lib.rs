//! `scenes`: the shared world model of pam.
//!
//! What it is for: the types and files every other pam crate agrees on.
//! - [`geometry`]: rigid poses (translation in mm), scalar-first quaternions, pinhole
//!   intrinsics in the OpenCV convention.
//! - [`mesh`]: one triangle-mesh type and its loaders (OBJ+MTL+texture, glTF/GLB, PLY, OFF).
//! - [`model`] and [`catalogue`]: object models in millimetres with their BOP info (diameter,
//!   extent, symmetries), loaded from BOP or YCB-Video folders, or the built-in
//!   [`procedural`] objects when no folder is given.
//! - [`annotated`]: one RGB-D frame with its ground truth, whatever dataset it came from.
//! - [`bop`]: a writer and a reader for BOP dataset splits, as bop_toolkit reads them.
//! - [`real`]: readers for YCB-Video's native and DenseFusion's LineMod layouts, and the YCB
//!   mesh-to-`points.xyz` alignment.
//! - [`preset`]: TOML scene descriptions for the renderer, with the shipped presets.
//! - [`clouds`]: point-cloud classification sets (ModelNet40 meshes and resampled clouds).
//! - [`symmetry_finder`]: a model's discrete and continuous symmetries found from its mesh,
//!   by BOP's Hausdorff-distance rule, in `models_info.json` form.
//!
//! What it is not for: rendering (`render`), networks (`infer`), training (`train`). It has no
//! GPU or tensor dependency, so every crate can use it cheaply.
//!
//! Units: millimetres in files and in [`geometry::Pose`] (BOP convention); the networks
//! convert to metres at their boundary.

pub mod annotated;
pub mod bop;
pub mod catalogue;
pub mod clouds;
pub mod error;
pub mod geometry;
pub mod io;
pub mod listed_symmetries;
pub mod logging;
pub mod mesh;
pub mod model;
pub mod models_folder;
pub mod models_info;
pub mod preset;
pub mod procedural;
pub mod real;
pub mod sampling;
pub mod symmetry;
pub mod symmetry_finder;

pub use annotated::{AnnotatedFrame, AnnotatedObject};
pub use catalogue::Catalogue;
pub use error::{Error, Result};
pub use geometry::{Intrinsics, Pose, Quaternion};
/// The vector maths crate of the public API (poses, intrinsics), re-exported so dependants use
/// the same version.
pub use glam;
pub use mesh::{LoadOptions, Mesh};
pub use model::{ModelInfo, ObjectModel};
