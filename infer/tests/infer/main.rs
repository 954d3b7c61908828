//! pam-infer's integration tests, linked into one binary: each test binary links all of burn,
//! so one binary instead of eight keeps the build's disk use and link time down.

#[path = "../../../scenes/tests/common/mod.rs"]
mod common;

use std::sync::{Mutex, MutexGuard};

/// burn's device generator is one per process: tests that initialise networks or seed it take
/// turns, so a seeded initialisation is not interleaved with another test's draws.
static DEVICE_RNG: Mutex<()> = Mutex::new(());

fn rng_turn() -> MutexGuard<'static, ()> {
    DEVICE_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

mod densefusion_fixture;
mod eval;
mod metrics;
mod overlay;
mod params;
mod pipeline;
mod pipeline_input;
mod point_input;
mod segnet;
