//! `pam-infer`: the PAM pose network and the fixed-weight inference pipeline (issue: infer).
//!
//! Built on `scenes`; not yet implemented beyond this crate skeleton.
