//! Choosing the burn backend at run time. One code path: every network runs on whichever
//! [`Device`] this returns. Which backends exist is decided by Cargo features: `flex` (the
//! default, pure-Rust CPU), `ndarray` (deprecated CPU backend) and `wgpu` (GPU).
//!
//! Names: `flex`, `ndarray`, `wgpu` (wgpu's default adapter: a high-power GPU first, or the
//! adapter `CUBECL_WGPU_DEFAULT_DEVICE` names), `wgpu:N` (the N-th discrete GPU, from 0),
//! `wgpu:integrated:N`, `wgpu:virtual:N`, and `wgpu:cpu` (a CPU Vulkan driver such as Mesa's
//! lavapipe, which runs the GPU kernels without a GPU).

use burn::prelude::*;
use burn::tensor::DeviceKind;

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

/// A parsed backend name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BackendName {
    Flex,
    Ndarray,
    Wgpu(DeviceKind),
}

impl BackendName {
    /// Parses a name of the module's list; the error names what was expected.
    pub fn parse(name: &str) -> Result<BackendName> {
        let bad = |what: &str| {
            InferError::Invalid(format!(
                "backend `{name}`: {what}; expected flex, ndarray, wgpu, wgpu:N (the N-th \
                 discrete GPU), wgpu:integrated:N, wgpu:virtual:N or wgpu:cpu"
            ))
        };
        let index = |n: &str| {
            n.parse::<usize>()
                .map_err(|_| bad("the index is not a number"))
        };
        Ok(match name.split(':').collect::<Vec<_>>().as_slice() {
            ["flex"] => BackendName::Flex,
            ["ndarray"] => BackendName::Ndarray,
            ["wgpu"] => BackendName::Wgpu(DeviceKind::DefaultDevice),
            ["wgpu", "cpu"] => BackendName::Wgpu(DeviceKind::Cpu),
            ["wgpu", "integrated", n] => BackendName::Wgpu(DeviceKind::IntegratedGpu(index(n)?)),
            ["wgpu", "virtual", n] => BackendName::Wgpu(DeviceKind::VirtualGpu(index(n)?)),
            ["wgpu", n] => BackendName::Wgpu(DeviceKind::DiscreteGpu(index(n)?)),
            _ => return Err(bad("unknown name")),
        })
    }
}

/// The device for a backend name (see the module's list); `None` takes burn's default (the
/// `BURN_DEVICE` environment variable, else the first compiled backend, GPUs first).
pub fn device(name: Option<&str>) -> Result<Device> {
    let Some(name) = name else {
        return Ok(Device::default());
    };
    let missing = || {
        InferError::Invalid(format!(
            "backend `{name}`: this build has {:?} (enable the Cargo feature of the same name)",
            available()
        ))
    };
    match BackendName::parse(name)? {
        #[cfg(feature = "flex")]
        BackendName::Flex => Ok(Device::flex()),
        #[cfg(feature = "ndarray")]
        #[allow(deprecated)]
        BackendName::Ndarray => Ok(Device::ndarray()),
        #[cfg(feature = "wgpu")]
        BackendName::Wgpu(kind) => Ok(Device::wgpu(kind)),
        #[allow(unreachable_patterns)]
        _ => Err(missing()),
    }
}

/// The devices of a comma-separated list of names (`wgpu:0,wgpu:1`), for data-parallel
/// training. A name listed twice is an error: one device would hold two copies.
pub fn devices(list: &str) -> Result<Vec<Device>> {
    let names: Vec<&str> = list.split(',').map(str::trim).collect();
    if names.iter().any(|n| n.is_empty()) {
        return Err(InferError::Invalid(format!(
            "devices `{list}`: expected backend names separated by commas, such as wgpu:0,wgpu:1"
        )));
    }
    for (i, name) in names.iter().enumerate() {
        if names[..i].contains(name) {
            return Err(InferError::Invalid(format!(
                "devices `{list}`: `{name}` is listed twice; expected each device once"
            )));
        }
    }
    names.iter().map(|n| device(Some(n))).collect()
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

/// What runs the backend `name`, for logs: for wgpu names the adapter of that kind among
/// those wgpu lists for Vulkan, Metal and DX12 (its name, type, graphics API and driver),
/// chosen as burn's wgpu runtime chooses it (the kind's N-th adapter; for plain `wgpu` a
/// discrete GPU first); for the CPU backends the name itself.
pub fn describe(name: &str) -> Result<String> {
    match BackendName::parse(name)? {
        BackendName::Wgpu(kind) => wgpu_adapter(kind),
        _ => Ok(name.to_string()),
    }
}

/// `name`, and for wgpu names the adapter ([`describe`]) after it, for reports.
pub fn named_with_adapter(name: &str) -> String {
    match describe(name) {
        Ok(what) if what != name => format!("{name}: {what}"),
        _ => name.to_string(),
    }
}

#[cfg(not(feature = "wgpu"))]
fn wgpu_adapter(_kind: DeviceKind) -> Result<String> {
    Err(InferError::Invalid(
        "this build has no wgpu backend (enable the Cargo feature `wgpu`)".into(),
    ))
}

#[cfg(feature = "wgpu")]
fn wgpu_adapter(kind: DeviceKind) -> Result<String> {
    use wgpu::DeviceType;
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapters: Vec<wgpu::AdapterInfo> =
        block_on(instance.enumerate_adapters(wgpu::Backends::PRIMARY))
            .iter()
            .map(|a| a.get_info())
            .collect();
    if adapters.is_empty() {
        return Err(InferError::Invalid(
            "wgpu finds no adapter: no GPU driver and no CPU Vulkan driver (Debian: apt-get \
             install mesa-vulkan-drivers for lavapipe)"
                .into(),
        ));
    }
    let of_type = |t: DeviceType, n: usize| adapters.iter().filter(|a| a.device_type == t).nth(n);
    let chosen = match kind {
        DeviceKind::DiscreteGpu(n) => of_type(DeviceType::DiscreteGpu, n),
        DeviceKind::IntegratedGpu(n) => of_type(DeviceType::IntegratedGpu, n),
        DeviceKind::VirtualGpu(n) => of_type(DeviceType::VirtualGpu, n),
        DeviceKind::Cpu => of_type(DeviceType::Cpu, 0),
        _ => [
            DeviceType::DiscreteGpu,
            DeviceType::IntegratedGpu,
            DeviceType::VirtualGpu,
            DeviceType::Cpu,
            DeviceType::Other,
        ]
        .into_iter()
        .find_map(|t| of_type(t, 0)),
    };
    let listed = || {
        adapters
            .iter()
            .map(|a| format!("{} ({:?})", a.name, a.device_type))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let a = chosen.ok_or_else(|| {
        InferError::Invalid(format!(
            "no wgpu adapter of kind {kind:?}; wgpu lists {}",
            listed()
        ))
    })?;
    Ok(format!(
        "{} ({:?}, {:?}, driver {} {})",
        a.name, a.device_type, a.backend, a.driver, a.driver_info
    ))
}

/// The wgpu device a test compares with flex: `$PAM_TEST_BACKEND` where it names a wgpu
/// device (`wgpu:cpu` for lavapipe, as CI runs it), else `wgpu`. Its adapter is printed;
/// without one it panics with the reason, since a `--features wgpu` test run asks for the
/// GPU path to be tested.
#[cfg(feature = "wgpu")]
pub fn test_wgpu_device() -> Device {
    let name = test_wgpu_name();
    let adapter = describe(&name).unwrap_or_else(|e| panic!("PAM_TEST_BACKEND={name}: {e}"));
    eprintln!("wgpu tests on {name}: {adapter}");
    device(Some(&name)).expect("a wgpu build has wgpu devices")
}

#[cfg(feature = "wgpu")]
fn test_wgpu_name() -> String {
    std::env::var("PAM_TEST_BACKEND")
        .ok()
        .filter(|n| n.starts_with("wgpu"))
        .unwrap_or_else(|| "wgpu".into())
}

/// Runs a future that native wgpu resolves without waiting (adapter enumeration).
#[cfg(feature = "wgpu")]
fn block_on<F: std::future::Future>(future: F) -> F::Output {
    let mut future = std::pin::pin!(future);
    let mut context = std::task::Context::from_waker(std::task::Waker::noop());
    loop {
        if let std::task::Poll::Ready(out) = future.as_mut().poll(&mut context) {
            return out;
        }
        std::thread::yield_now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_to_the_device_kinds_and_bad_names_say_what_was_expected() {
        assert_eq!(BackendName::parse("flex").unwrap(), BackendName::Flex);
        assert_eq!(
            BackendName::parse("wgpu").unwrap(),
            BackendName::Wgpu(DeviceKind::DefaultDevice)
        );
        assert_eq!(
            BackendName::parse("wgpu:1").unwrap(),
            BackendName::Wgpu(DeviceKind::DiscreteGpu(1))
        );
        assert_eq!(
            BackendName::parse("wgpu:cpu").unwrap(),
            BackendName::Wgpu(DeviceKind::Cpu)
        );
        assert_eq!(
            BackendName::parse("wgpu:integrated:0").unwrap(),
            BackendName::Wgpu(DeviceKind::IntegratedGpu(0))
        );
        for bad in ["", "cuda", "wgpu:x", "wgpu:1:2", "flex:0", "wgpu:virtual"] {
            let err = BackendName::parse(bad).unwrap_err().to_string();
            assert!(
                err.contains(&format!("`{bad}`")) && err.contains("expected"),
                "{err}"
            );
        }
    }

    #[test]
    fn a_device_list_rejects_repeats_and_empty_names() {
        for (list, says) in [
            ("flex,flex", "listed twice"),
            ("flex,", "separated by commas"),
            ("flex,cuda", "`cuda`"),
        ] {
            let err = devices(list).unwrap_err().to_string();
            assert!(err.contains(says), "{list}: {err}");
        }
        #[cfg(feature = "flex")]
        assert_eq!(devices(" flex ").unwrap(), vec![Device::flex()]);
    }

    /// The adapter `$PAM_TEST_BACKEND` (or plain `wgpu`) runs on, printed; none is a failure.
    #[cfg(feature = "wgpu")]
    #[test]
    fn the_wgpu_adapter_is_found_and_named() {
        let name = test_wgpu_name();
        let adapter = describe(&name).unwrap();
        println!("{name} runs on {adapter}");
        assert!(named_with_adapter(&name).contains(&adapter));
    }

    #[cfg(not(feature = "wgpu"))]
    #[test]
    fn a_build_without_wgpu_names_the_feature() {
        let err = device(Some("wgpu:0")).unwrap_err().to_string();
        assert!(err.contains("Cargo feature"), "{err}");
    }
}
