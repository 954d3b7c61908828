//! Exclusive use of burn's device generator.
//!
//! The generator behind `Device::seed` and every random initialisation, dropout mask and
//! `Tensor::random` is one per process. Code on parallel threads that seeds it and expects
//! the seeded draws (tests above all: the harness runs them on parallel threads) locks it
//! first, so no other thread's draws interleave. Without the lock a test's inputs change from
//! run to run, and a tolerance that held once fails on the next machine.

use burn::prelude::*;
use std::sync::{Mutex, MutexGuard};

static DEVICE_RNG: Mutex<()> = Mutex::new(());

/// Holds the generator until the guard is dropped: for draws whose values do not matter but
/// which must not land between another holder's seed and its draws.
pub fn lock() -> MutexGuard<'static, ()> {
    DEVICE_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

/// Holds the generator and seeds it: the holder's draws are the same on every run.
pub fn seeded(device: &Device, seed: u64) -> MutexGuard<'static, ()> {
    let guard = lock();
    device.seed(seed);
    guard
}
