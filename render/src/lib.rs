//! `pam-render`: ray-traced BOP datasets of cluttered, occluded scenes (issue: render).
//!
//! Built on `scenes`; not yet implemented beyond this crate skeleton.
