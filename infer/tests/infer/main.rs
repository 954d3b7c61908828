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

/// The largest absolute difference between two equally long lists.
fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
