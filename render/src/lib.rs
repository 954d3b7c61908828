//! `pam-render`: ray-traced BOP datasets of cluttered, occluded scenes.
//!
//! What it is for: turning a catalogue of object models (`scenes`) and a scene preset into
//! BOP-format training data (RGB, z-depth, amodal and visible masks, exact poses) on CPUs.
//! What it is not for: reading datasets back (that is `scenes::bop`) or networks.
//!
//! Lengths are millimetres throughout: meshes, poses, depth.

pub mod accel;
pub mod annotate;
pub mod bench;
pub mod camera;
pub mod cloud_views;
pub mod compose;
pub mod export_mitsuba;
pub mod frame;
pub mod gbuffer;
pub mod job;
pub mod library;
pub mod models;
pub mod pbr;
pub mod preview;
pub mod scene;
pub mod sensor;
pub mod shade;
pub mod symmetries;
