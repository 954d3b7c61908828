//! pam-infer's integration tests, linked into one binary: each test binary links all of burn,
//! so one binary instead of eight keeps the build's disk use and link time down.

#[path = "../../../scenes/tests/common/mod.rs"]
mod common;

mod densefusion_fixture;
mod eval;
mod metrics;
mod overlay;
mod params;
mod pipeline;
mod pipeline_input;
mod point_input;
mod seg_eval;
mod segnet;
#[cfg(feature = "wgpu")]
mod wgpu;
