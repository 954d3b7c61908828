//! Data-parallel training on several devices in one process: a copy of each network on every
//! device after the first, refreshed from the first device's networks after each optimiser
//! step, and a group of units of work run one per device on its own thread.
//!
//! The rule that makes N devices give one device's result: a group never crosses an optimiser
//! step (it ends with the unit that brings the pending samples to the accumulation count),
//! every unit draws its dropout masks from its own seeded stream, and the gradients are
//! summed onto the first device in the units' order, the order one device adds them in.

use burn::prelude::*;
use pam_infer::model::{PoseNet, PoseRefineNet};
use pam_infer::weights::named::copy_onto;

use super::config::PoseTrainingConfig;
use crate::param_ids::with_path_ids;

/// The networks on the devices after the first, each with a flag saying whether it holds the
/// first device's current weights.
pub(crate) struct Replicas {
    devices: Vec<Device>,
    estimators: Vec<(PoseNet, bool)>,
    refiners: Vec<(PoseRefineNet, bool)>,
}

impl Replicas {
    /// Networks of `config`'s shapes on `devices` (those after the first), with the path ids
    /// the first device's networks have, so their gradients name the same parameters. Each
    /// is a network of its own: a clone moved with `fork` would share its BatchNorm running
    /// statistics (one `Arc` in burn) with the original and move them off the first device.
    pub fn new(devices: Vec<Device>, config: &PoseTrainingConfig) -> Self {
        let estimators = devices
            .iter()
            .map(|d| (with_path_ids(config.estimator.init(d), "estimator"), false))
            .collect();
        let refiners = devices
            .iter()
            .map(|d| (with_path_ids(config.refiner.init(d), "refiner"), false))
            .collect();
        Replicas {
            devices,
            estimators,
            refiners,
        }
    }

    /// Devices besides the first.
    pub fn len(&self) -> usize {
        self.devices.len()
    }

    /// Marks the estimator copies out of date (the first device's estimator stepped).
    pub fn estimator_stepped(&mut self) {
        self.estimators.iter_mut().for_each(|e| e.1 = false);
    }

    /// Marks the refiner copies out of date.
    pub fn refiner_stepped(&mut self) {
        self.refiners.iter_mut().for_each(|r| r.1 = false);
    }

    /// The estimator copies on the first `n` extra devices, brought up to date from `main`.
    pub fn estimators(&mut self, main: &PoseNet, n: usize) -> Vec<(&PoseNet, &Device)> {
        refresh(&mut self.estimators[..n], main);
        self.estimators[..n]
            .iter()
            .zip(&self.devices)
            .map(|(e, d)| (&e.0, d))
            .collect()
    }

    /// The estimator and refiner copies on the first `n` extra devices, up to date.
    pub fn both(
        &mut self,
        estimator: &PoseNet,
        refiner: &PoseRefineNet,
        n: usize,
    ) -> Vec<(&PoseNet, &PoseRefineNet, &Device)> {
        refresh(&mut self.estimators[..n], estimator);
        refresh(&mut self.refiners[..n], refiner);
        self.estimators[..n]
            .iter()
            .zip(&self.refiners[..n])
            .zip(&self.devices)
            .map(|((e, r), d)| (&e.0, &r.0, d))
            .collect()
    }
}

/// Copies `main`'s weights and running statistics into every out-of-date copy (through the
/// host: the copies may sit on another backend).
fn refresh<M: Module>(copies: &mut [(M, bool)], main: &M) {
    for (copy, fresh) in copies.iter_mut().filter(|c| !c.1) {
        *copy = copy_onto(main, copy.clone())
            .expect("a replica has its source's configuration")
            .train();
        *fresh = true;
    }
}

/// Runs `work(i)` for every `i < n`: 0 on the calling thread, the others each on its own
/// thread, and returns the results in order. Each device has its own queue, so the units run
/// side by side on GPUs; on one CPU backend they share its cores.
pub(crate) fn run_parallel<T: Send>(n: usize, work: impl Fn(usize) -> T + Sync) -> Vec<T> {
    if n == 1 {
        return vec![work(0)];
    }
    std::thread::scope(|scope| {
        let work = &work;
        let others: Vec<_> = (1..n).map(|i| scope.spawn(move || work(i))).collect();
        let mut out = vec![work(0)];
        out.extend(
            others
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))),
        );
        out
    })
}
