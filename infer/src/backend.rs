//! Choosing the burn backend at run time. One code path: every network runs on whichever
//! [`Device`] this returns. Which backends exist is decided by Cargo features: `flex` (the
//! default, pure-Rust CPU), `ndarray` (deprecated CPU backend) and `wgpu` (GPU).

use burn::prelude::*;

use crate::error::{InferError, Result};

/// The backends compiled into this build, by the names [`device`] accepts.
pub fn available() -> Vec<&'static str> {
    let mut names = Vec::new();
    if cfg!(feature = "flex") {
        names.push("flex");
    }
    if cfg!(feature = "ndarray") {
        names.push("ndarray");
    }
    if cfg!(feature = "wgpu") {
        names.push("wgpu");
    }
    names
}

/// The device for a backend name (`flex`, `ndarray`, `wgpu`); `None` takes burn's default
/// (the `BURN_DEVICE` environment variable, else the first compiled backend, GPUs first).
pub fn device(name: Option<&str>) -> Result<Device> {
    let unknown = |name: &str| {
        InferError::Invalid(format!(
            "backend `{name}`: this build has {:?} (enable the Cargo feature of the same name)",
            available()
        ))
    };
    match name {
        None => Ok(Device::default()),
        #[cfg(feature = "flex")]
        Some("flex") => Ok(Device::flex()),
        #[cfg(feature = "ndarray")]
        #[allow(deprecated)]
        Some("ndarray") => Ok(Device::ndarray()),
        #[cfg(feature = "wgpu")]
        Some("wgpu") => Ok(Device::wgpu(DeviceKind::DefaultDevice)),
        Some(other) => Err(unknown(other)),
    }
}

/// The CPU device the jobs without a `--device` option run on (the quickstart, parameter
/// counts, benchmarks): flex where compiled in, else burn's default (ndarray in a
/// `--no-default-features --features ndarray` build).
pub fn cpu() -> Device {
    #[cfg(feature = "flex")]
    {
        Device::flex()
    }
    #[cfg(not(feature = "flex"))]
    {
        Device::default()
    }
}
