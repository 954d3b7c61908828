//! The estimator and refiner training steps (DenseFusion's `tools/train.py`): batch 1 or
//! batches of one crop size, the gradients of `accumulation` samples summed per Adam step,
//! the refiner trained on the frozen estimator's best hypothesis with one backward per
//! refinement iteration.

use std::path::Path;

use burn::optim::{GradientsAccumulator, ModuleOptimizer};
use burn::prelude::*;
use pam_infer::model::dropout_stream;
use pam_infer::model::{PoseNet, PoseRefineNet};
use pam_infer::weights::native::{load_module, save_module};

use super::config::PoseTrainingConfig;
use super::replicas::{Replicas, run_parallel};
pub use super::steps::SampleStats;
use super::steps::{LossSettings, estimator_unit, frozen_estimate, refiner_unit, scalar};
use crate::data::PoseSample;
use crate::error::{Result, TrainError};
use crate::loss::refiner_loss;
use crate::optim_state;
use crate::param_ids::with_path_ids;
use crate::schedule::{Phase, Schedule, Transition};

const ESTIMATOR_FILE: &str = "estimator.safetensors";
const REFINER_FILE: &str = "refiner.safetensors";

/// The networks, the optimiser and the schedule of one run.
pub struct PoseTrainer {
    config: PoseTrainingConfig,
    /// The device the networks, their gradients and the optimiser live on.
    device: Device,
    /// Copies of the networks on the other devices of a data-parallel run.
    replicas: Replicas,
    estimator: PoseNet,
    refiner: PoseRefineNet,
    optim: ModuleOptimizer,
    estimator_grads: GradientsAccumulator<PoseNet>,
    refiner_grads: GradientsAccumulator<PoseRefineNet>,
    /// Samples accumulated since the last optimiser step.
    pending: usize,
    schedule: Schedule,
    /// The epoch [`seed_epoch`](Self::seed_epoch) named and the units of work trained in it:
    /// the key of each unit's dropout stream.
    epoch: usize,
    units: u64,
}

impl PoseTrainer {
    /// Fresh networks on `device` (an autodiff device), initialised from the config's seed.
    pub fn new(config: PoseTrainingConfig, device: Device) -> Result<Self> {
        Self::on_devices(config, vec![device])
    }

    /// Fresh networks, initialised from the config's seed, trained data-parallel on
    /// `devices` (autodiff devices; the first holds the networks and the optimiser). Each
    /// device takes one unit of work at a time (an estimator batch, a refiner sample), and
    /// the result is one device's for the same samples up to float rounding, except the
    /// BatchNorm running statistics, which follow the first device's units (as PyTorch's
    /// DistributedDataParallel keeps rank 0's buffers).
    pub fn on_devices(config: PoseTrainingConfig, devices: Vec<Device>) -> Result<Self> {
        config.check()?;
        let Some(device) = devices.first().cloned() else {
            return Err(TrainError::Invalid(
                "training needs at least one device".into(),
            ));
        };
        if let Some(d) = devices.iter().find(|d| !d.is_autodiff()) {
            return Err(TrainError::Invalid(format!(
                "training needs autodiff devices (Device::flex().autodiff()); {d:?} is not one"
            )));
        }
        device.seed(config.seed);
        let estimator = with_path_ids(config.estimator.init(&device), "estimator");
        let refiner = with_path_ids(config.refiner.init(&device), "refiner");
        let replicas = Replicas::new(devices[1..].to_vec(), &config);
        let schedule = Schedule::new(config.learning_rate, config.w);
        let optim = adam(&config);
        Ok(PoseTrainer {
            config,
            device,
            replicas,
            estimator,
            refiner,
            optim,
            estimator_grads: GradientsAccumulator::new(),
            refiner_grads: GradientsAccumulator::new(),
            pending: 0,
            schedule,
            epoch: 0,
            units: 0,
        })
    }

    pub fn config(&self) -> &PoseTrainingConfig {
        &self.config
    }

    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// The device holding the networks and the optimiser.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Devices training side by side (1 unless data-parallel).
    pub fn device_count(&self) -> usize {
        1 + self.replicas.len()
    }

    /// Samples whose gradients wait for the next optimiser step.
    pub fn pending_samples(&self) -> usize {
        self.pending
    }

    /// The estimator for inference (no autodiff, dropout off).
    pub fn estimator(&self) -> PoseNet {
        self.estimator.valid()
    }

    /// The refiner for inference.
    pub fn refiner(&self) -> PoseRefineNet {
        self.refiner.valid()
    }

    /// Starts epoch `epoch`: each unit of work after this draws its dropout masks from a
    /// stream keyed by (seed, epoch, the unit's place in the epoch), so an epoch's randomness
    /// depends neither on where an earlier process stopped nor on the devices.
    pub fn seed_epoch(&mut self, epoch: usize) {
        self.epoch = epoch;
        self.units = 0;
    }

    fn unit_seed(&self, unit: u64) -> u64 {
        crate::data::seeds::derive_seed(self.config.seed, &[0xd70, self.epoch as u64, unit])
    }

    fn settings(&self) -> LossSettings {
        LossSettings {
            w: self.schedule.w,
            centroid_weight: self.config.centroid_loss_weight,
            refine_iterations: self.config.refine_iterations,
        }
    }

    /// One training sample: forward, loss, backward, and an optimiser step every
    /// `accumulation` samples.
    pub fn train_sample(&mut self, sample: &PoseSample) -> SampleStats {
        self.train_batch(std::slice::from_ref(sample))[0]
    }

    /// Samples of one crop size (a [`crate::data::SizeBatcher`] batch) in one estimator
    /// forward and backward pass: the loss is the sum of the samples' losses, so the gradient
    /// is the sum of theirs, as when they are trained one by one and accumulated. An
    /// optimiser step follows once `accumulation` samples are pending. The refiner phase
    /// takes the samples one by one.
    ///
    /// # Panics
    /// When `samples` is empty or mixes crop sizes.
    pub fn train_batch(&mut self, samples: &[PoseSample]) -> Vec<SampleStats> {
        self.train_batches(&[samples])
    }

    /// Batches as [`train_batch`](Self::train_batch) takes them, in order, one per device at
    /// a time: the same result as calling it on each in turn (up to float rounding on
    /// several devices), in a fraction of the time on several. Stats come in sample order.
    pub fn train_batches(&mut self, batches: &[&[PoseSample]]) -> Vec<SampleStats> {
        let (units, threshold): (Vec<&[PoseSample]>, usize) = match self.schedule.phase {
            Phase::Estimator => (batches.to_vec(), self.config.accumulation),
            Phase::Refiner => (
                batches
                    .iter()
                    .flat_map(|b| b.iter().map(std::slice::from_ref))
                    .collect(),
                self.config.refine_accumulation,
            ),
        };
        let mut stats = Vec::new();
        let mut rest = units.as_slice();
        while !rest.is_empty() {
            // A group ends at the unit that brings an optimiser step.
            let mut take = 0;
            let mut pending = self.pending;
            while take < rest.len() && take < self.device_count() {
                pending += rest[take].len();
                take += 1;
                if pending >= threshold {
                    break;
                }
            }
            let (group, tail) = rest.split_at(take);
            rest = tail;
            stats.extend(self.train_group(group));
            if self.pending >= threshold {
                self.step();
            }
        }
        stats
    }

    /// Units of work, one per device, their gradients summed onto the first device in order.
    fn train_group(&mut self, group: &[&[PoseSample]]) -> Vec<SampleStats> {
        let seeds: Vec<u64> = (0..group.len() as u64)
            .map(|i| self.unit_seed(self.units + i))
            .collect();
        self.units += group.len() as u64;
        self.pending += group.iter().map(|u| u.len()).sum::<usize>();
        let s = self.settings();
        let extra = group.len() - 1;
        let main = &self.device;
        match self.schedule.phase {
            Phase::Estimator => {
                let mut nets = vec![(&self.estimator, main)];
                nets.extend(self.replicas.estimators(&self.estimator, extra));
                let out = run_parallel(group.len(), |i| {
                    let (net, device) = nets[i];
                    dropout_stream(seeds[i], || estimator_unit(net, group[i], device, s))
                });
                let mut stats = Vec::new();
                for (grads, st) in out {
                    let grads = grads.to_device(main, &self.estimator);
                    self.estimator_grads.accumulate(&self.estimator, grads);
                    stats.extend(st);
                }
                stats
            }
            Phase::Refiner => {
                let mut nets = vec![(&self.estimator, &self.refiner, main)];
                nets.extend(self.replicas.both(&self.estimator, &self.refiner, extra));
                let out = run_parallel(group.len(), |i| {
                    let (e, r, device) = nets[i];
                    dropout_stream(seeds[i], || refiner_unit(e, r, &group[i][0], device, s))
                });
                let mut stats = Vec::new();
                for (grads, st) in out {
                    let grads = grads.to_device(main, &self.refiner);
                    self.refiner_grads.accumulate(&self.refiner, grads);
                    stats.push(st);
                }
                stats
            }
        }
    }

    /// Applies the accumulated gradients (also called at the end of an epoch, so that no
    /// partial sum crosses a checkpoint).
    pub fn step(&mut self) {
        if self.pending == 0 {
            return;
        }
        let lr = self.schedule.learning_rate;
        match self.schedule.phase {
            Phase::Estimator => {
                let grads = self.estimator_grads.grads();
                self.estimator = self.optim.step(lr, self.estimator.clone(), grads);
                self.replicas.estimator_stepped();
            }
            Phase::Refiner => {
                let grads = self.refiner_grads.grads();
                self.refiner = self.optim.step(lr, self.refiner.clone(), grads);
                self.replicas.refiner_stepped();
            }
        }
        self.pending = 0;
    }

    /// The distance (metres) of one validation sample: the estimator's most confident
    /// hypothesis, refined `refine_iterations` times once the refiner trains. No autodiff.
    pub fn validate_sample(&self, sample: &PoseSample) -> f64 {
        let e = frozen_estimate(&self.estimator, sample, &self.device, self.schedule.w);
        let l = e.loss;
        if self.schedule.phase == Phase::Estimator {
            return scalar(l.distance_m);
        }
        let refiner = self.refiner.valid();
        let (mut points, mut target) = (l.new_points, l.new_target);
        let mut distance = scalar(l.distance_m);
        for _ in 0..self.config.refine_iterations {
            let (q, tr) = refiner.forward(points.clone(), e.embedding.clone(), e.class.clone());
            let r = refiner_loss(
                q,
                tr,
                e.model_points.clone(),
                target,
                points,
                sample.symmetric,
            );
            distance = scalar(r.loss);
            points = r.new_points;
            target = r.new_target;
        }
        distance
    }

    /// Feeds epoch `epoch`'s mean validation distance to the schedule; on a decay or on the
    /// start of refinement the optimiser is rebuilt (fresh moments), as DenseFusion does.
    pub fn observe(&mut self, distance_m: f64, epoch: usize) -> Transition {
        self.step();
        let t = self
            .schedule
            .observe(distance_m, epoch, &self.config.schedule_rule());
        if t.decayed || t.started_refining {
            self.optim = adam(&self.config);
            self.estimator_grads = GradientsAccumulator::new();
            self.refiner_grads = GradientsAccumulator::new();
        }
        t
    }

    /// The estimator gradients summed since the last step, taken out (for the wgpu tests).
    #[cfg(all(test, feature = "wgpu"))]
    pub(crate) fn take_estimator_grads(&mut self) -> burn::optim::GradientsParams {
        self.pending = 0;
        self.estimator_grads.grads()
    }

    /// Writes the networks and the optimiser state into `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        save_module(&self.estimator, &dir.join(ESTIMATOR_FILE))?;
        save_module(&self.refiner, &dir.join(REFINER_FILE))?;
        optim_state::save(&self.optim, dir)
    }

    /// Restores what [`save`](Self::save) wrote, and the schedule state saved beside it.
    pub fn load(&mut self, dir: &Path, schedule: Schedule) -> Result<()> {
        self.step();
        self.estimator = load_module(self.estimator.clone(), &dir.join(ESTIMATOR_FILE))?.train();
        self.refiner = load_module(self.refiner.clone(), &dir.join(REFINER_FILE))?.train();
        self.optim = optim_state::load(adam(&self.config), dir, "a pose checkpoint")?;
        self.estimator_grads = GradientsAccumulator::new();
        self.refiner_grads = GradientsAccumulator::new();
        self.replicas.estimator_stepped();
        self.replicas.refiner_stepped();
        self.schedule = schedule;
        Ok(())
    }
}

fn adam(config: &PoseTrainingConfig) -> ModuleOptimizer {
    crate::optim::adam(config.adam_epsilon as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::synthetic_batch as samples;
    use crate::data::stack_tensors;
    use crate::pose::steps::batch_loss;
    use pam_infer::model::PoseNetConfig;

    /// A batch's forward pass gives each sample what it gets alone, and the gradient of the
    /// summed loss is the sum of the samples' gradients: batching changes the speed only. The
    /// base network: PAM's BatchNorm layers normalise over the whole batch while training,
    /// as PyTorch's do, so there the samples of a batch see each other's statistics.
    #[test]
    fn a_batch_gives_the_sum_of_its_samples_gradients() {
        let dev = Device::flex().autodiff();
        let _rng = pam_infer::device_rng::seeded(&dev, 3);
        let net_cfg = PoseNetConfig::cpu(24, 2)
            .with_crop_scale(1.0)
            .with_sites(Vec::new());
        let net = net_cfg.init(&dev);
        let s = samples(&net_cfg);
        // The colour embedding from the inference network (no dropout), the same for both.
        let frozen = net.valid();
        let inner = dev.clone().inner();
        let embed = |ss: &[PoseSample]| {
            let t = stack_tensors(ss, &inner);
            frozen.embed(t.image, t.choose).autodiff()
        };
        let grad_of = |loss: Tensor<1>| {
            let g = loss.backward();
            let w = net.head_r.conv1.weight.grad(&g).unwrap();
            w.into_data().try_to_vec::<f32>().unwrap()
        };

        let t = stack_tensors(&s, &dev);
        let out = net.estimate(t.points.clone(), embed(&s), t.class.clone());
        let (loss, stats) = batch_loss(&out, &t, &s, 0.015, 1.0);
        let batched = grad_of(loss);

        let mut summed = vec![0.0f32; batched.len()];
        for (i, one) in s.iter().enumerate() {
            let one = std::slice::from_ref(one);
            let t = stack_tensors(one, &dev);
            let out = net.estimate(t.points.clone(), embed(one), t.class.clone());
            let (loss, alone) = batch_loss(&out, &t, one, 0.015, 1.0);
            assert!(
                (alone[0].loss - stats[i].loss).abs() < 1e-5,
                "sample {i} loss: {} alone, {} in the batch",
                alone[0].loss,
                stats[i].loss
            );
            assert_eq!(
                alone[0].distance_m, stats[i].distance_m,
                "sample {i} distance"
            );
            for (a, g) in summed.iter_mut().zip(grad_of(loss)) {
                *a += g;
            }
        }
        let scale = summed.iter().fold(0.0f32, |m, g| m.max(g.abs()));
        assert!(scale > 0.0, "the gradient is zero");
        for (k, (a, b)) in batched.iter().zip(&summed).enumerate() {
            assert!(
                (a - b).abs() <= 1e-4 * scale,
                "weight {k}: batch {a}, summed {b}"
            );
        }
    }

    #[test]
    fn the_optimiser_steps_once_accumulation_samples_are_pending() {
        let net = PoseNetConfig::cpu(24, 2).with_crop_scale(1.0);
        let s = samples(&net);
        let config = PoseTrainingConfig::new(
            "test".into(),
            net.clone(),
            net.matching_refiner(),
            crate::data::SampleOptions {
                num_points: 24,
                num_model_points: 30,
                crop_scale: 1.0,
                ..crate::data::SampleOptions::ycb()
            },
        )
        .with_batch_size(3)
        .with_accumulation(4);
        // The initialisation seeds and draws from the process's generator, which other tests
        // share: without the lock it lands between another test's seed and its draws.
        let _rng = pam_infer::device_rng::lock();
        let mut trainer = PoseTrainer::new(config, Device::flex().autodiff()).unwrap();
        assert_eq!(trainer.train_batch(&s).len(), 3);
        assert_eq!(trainer.pending, 3, "3 of 4: no step yet");
        trainer.train_batch(&s[..1]);
        assert_eq!(trainer.pending, 0, "the fourth sample steps");
    }

    /// Five units through `devices` (one device listed `n` times: each copy a network of its
    /// own, each on its own thread) from the same seed, accumulation 3: the stats and the
    /// trained network's weights, and the weights it started from.
    fn train_on(
        devices: Vec<Device>,
        refine: bool,
    ) -> (Vec<SampleStats>, Vec<Vec<f32>>, Vec<Vec<f32>>) {
        let net = PoseNetConfig::cpu(24, 2).with_crop_scale(1.0);
        let s = samples(&net);
        let mut config = PoseTrainingConfig::new(
            "test".into(),
            net.clone(),
            net.matching_refiner(),
            crate::data::SampleOptions {
                num_points: 24,
                num_model_points: 30,
                crop_scale: 1.0,
                ..crate::data::SampleOptions::ycb()
            },
        )
        .with_accumulation(3);
        config.refine_accumulation = 3;
        // The initialisation draws from the process's generator, which other tests share.
        let _rng = pam_infer::device_rng::lock();
        let mut trainer = PoseTrainer::on_devices(config, devices).unwrap();
        trainer.seed_epoch(1);
        if refine {
            trainer.schedule.phase = Phase::Refiner;
        }
        let weights = |t: &PoseTrainer| -> Vec<Vec<f32>> {
            let host = if refine {
                pam_infer::weights::named::collect(&t.refiner(), true)
            } else {
                pam_infer::weights::named::collect(&t.estimator(), true)
            };
            host.into_iter()
                .filter(|(name, _)| !pam_infer::weights::named::is_running_stat(name))
                .map(|(_, t)| t.data)
                .collect()
        };
        let before = weights(&trainer);
        let units: Vec<&[PoseSample]> = [0, 1, 2, 0, 1].iter().map(|&i| &s[i..i + 1]).collect();
        let stats = trainer.train_batches(&units);
        assert_eq!(trainer.pending, 2, "one step after the third unit");
        trainer.step();
        (stats, weights(&trainer), before)
    }

    /// Two and three copies on one device give one device's losses and parameters, bit for
    /// bit (the gradients are summed in the same order), in both phases: the units of a group
    /// train on replicas refreshed after each step, and no group crosses a step. (The
    /// BatchNorm running statistics follow the first device's units and are not compared.)
    #[test]
    fn data_parallel_training_gives_one_devices_result() {
        let dev = Device::flex().autodiff();
        for refine in [false, true] {
            let (stats, one, before) = train_on(vec![dev.clone()], refine);
            assert_ne!(one, before, "refine {refine}: the weights did not move");
            for n in [2, 3] {
                let (stats_n, weights_n, _) = train_on(vec![dev.clone(); n], refine);
                assert_eq!(stats_n, stats, "refine {refine}, {n} devices: stats");
                assert!(
                    weights_n == one,
                    "refine {refine}, {n} devices: weights differ"
                );
            }
        }
    }
}
