//! `pam-train`: training the PAM pose network, refiner and segmentation decoder (issue: train).
//!
//! Built on `scenes`; not yet implemented beyond this crate skeleton.
