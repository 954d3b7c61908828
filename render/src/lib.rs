//! `pam-render`: ray-traced BOP datasets of cluttered, occluded scenes.
//!
//! What it is for: turning a catalogue of object models (`scenes`) and a scene preset into
//! BOP-format training data (RGB, z-depth, amodal and visible masks, exact poses) on CPUs.
//! What it is not for: reading datasets back (that is `scenes::bop`) or networks.
//!
//! Lengths are millimetres throughout: meshes, poses, depth.

pub mod accel;
pub mod annotate;
pub mod camera;
pub mod compose;
pub mod gbuffer;
pub mod library;
pub mod models;
pub mod scene;
pub mod sensor;
pub mod shade;
