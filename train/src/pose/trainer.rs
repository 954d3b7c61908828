//! The estimator and refiner training steps (DenseFusion's `tools/train.py`): batch 1 or
//! batches of one crop size, the gradients of `accumulation` samples summed per Adam step,
//! the refiner trained on the frozen estimator's best hypothesis with one backward per
//! refinement iteration.

use std::path::Path;

use burn::optim::{GradientsAccumulator, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use pam_infer::model::{PoseNet, PoseOutput, PoseRefineNet};
use pam_infer::weights::native::{load_module, save_module};

use super::config::PoseTrainingConfig;
use crate::data::{PoseSample, PoseTensors, stack_tensors};
use crate::error::{Result, TrainError};
use crate::loss::{estimator_loss, refiner_loss};
use crate::param_ids::with_path_ids;
use crate::schedule::{Phase, Schedule, Transition};

const ESTIMATOR_FILE: &str = "estimator.safetensors";
const REFINER_FILE: &str = "refiner.safetensors";
const OPTIMIZER_FILE: &str = "optimizer.bpk";

/// What one sample gave: the loss and the distance of its most confident hypothesis (after
/// the refinement iterations in the refiner phase), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleStats {
    pub loss: f64,
    pub distance_m: f64,
}

/// What [`PoseTrainer::frozen_estimate`] gives the refiner steps (no autodiff).
struct FrozenEstimate {
    loss: crate::loss::EstimatorLoss,
    embedding: Tensor<3>,
    class: Tensor<1, Int>,
    model_points: Tensor<3>,
}

/// The networks, the optimiser and the schedule of one run.
pub struct PoseTrainer {
    config: PoseTrainingConfig,
    device: Device,
    estimator: PoseNet,
    refiner: PoseRefineNet,
    optim: ModuleOptimizer,
    estimator_grads: GradientsAccumulator<PoseNet>,
    refiner_grads: GradientsAccumulator<PoseRefineNet>,
    /// Samples accumulated since the last optimiser step.
    pending: usize,
    schedule: Schedule,
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

impl PoseTrainer {
    /// Fresh networks on `device` (an autodiff device), initialised from the config's seed.
    pub fn new(config: PoseTrainingConfig, device: Device) -> Result<Self> {
        config.check()?;
        if !device.is_autodiff() {
            return Err(TrainError::Invalid(
                "training needs an autodiff device (Device::flex().autodiff())".into(),
            ));
        }
        device.seed(config.seed);
        let estimator = with_path_ids(config.estimator.init(&device), "estimator");
        let refiner = with_path_ids(config.refiner.init(&device), "refiner");
        let schedule = Schedule::new(config.learning_rate, config.w);
        let optim = adam(&config);
        Ok(PoseTrainer {
            config,
            device,
            estimator,
            refiner,
            optim,
            estimator_grads: GradientsAccumulator::new(),
            refiner_grads: GradientsAccumulator::new(),
            pending: 0,
            schedule,
        })
    }

    pub fn config(&self) -> &PoseTrainingConfig {
        &self.config
    }

    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    pub fn device(&self) -> &Device {
        &self.device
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

    /// Seeds the device's generator (dropout) for an epoch, so that an epoch's randomness does
    /// not depend on where an earlier process stopped.
    pub fn seed_epoch(&self, epoch: usize) {
        self.device.seed(crate::data::seeds::derive_seed(
            self.config.seed,
            &[0xd70, epoch as u64],
        ));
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
        match self.schedule.phase {
            Phase::Estimator => self.estimator_batch(samples),
            Phase::Refiner => samples.iter().map(|s| self.refiner_sample(s)).collect(),
        }
    }

    fn estimator_batch(&mut self, samples: &[PoseSample]) -> Vec<SampleStats> {
        let t = stack_tensors(samples, &self.device);
        let out = self.estimator.forward(
            t.image.clone(),
            t.points.clone(),
            t.choose.clone(),
            t.class.clone(),
        );
        let (loss, stats) = batch_loss(
            &out,
            &t,
            samples,
            self.schedule.w,
            self.config.centroid_loss_weight,
        );
        let grads = GradientsParams::from_grads(loss.backward(), &self.estimator);
        self.estimator_grads.accumulate(&self.estimator, grads);
        self.pending += samples.len();
        if self.pending >= self.config.accumulation {
            self.step();
        }
        stats
    }

    fn refiner_sample(&mut self, sample: &PoseSample) -> SampleStats {
        let e = self.frozen_estimate(sample);
        let ad = |x: Tensor<3>| x.autodiff();
        let emb = ad(e.embedding);
        let class = e.class.autodiff();
        let model_points = ad(e.model_points);
        let l = e.loss;
        let (mut points, mut target) = (ad(l.new_points), ad(l.new_target));
        let mut last = SampleStats {
            loss: 0.0,
            distance_m: scalar(l.distance_m),
        };
        for _ in 0..self.config.refine_iterations {
            let (q, tr) = self
                .refiner
                .forward(points.clone(), emb.clone(), class.clone());
            let r = refiner_loss(
                q,
                tr,
                model_points.clone(),
                target,
                points,
                sample.symmetric,
            );
            let d = scalar(r.loss.clone());
            last = SampleStats {
                loss: d,
                distance_m: d,
            };
            let grads = GradientsParams::from_grads(r.loss.backward(), &self.refiner);
            self.refiner_grads.accumulate(&self.refiner, grads);
            points = r.new_points;
            target = r.new_target;
        }
        self.pending += 1;
        if self.pending >= self.config.refine_accumulation {
            self.step();
        }
        last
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
            }
            Phase::Refiner => {
                let grads = self.refiner_grads.grads();
                self.refiner = self.optim.step(lr, self.refiner.clone(), grads);
            }
        }
        self.pending = 0;
    }

    /// The estimator without autodiff and in eval mode (no dropout) on one sample, with its
    /// loss: the refiner's input while it trains, and every validation.
    fn frozen_estimate(&self, sample: &PoseSample) -> FrozenEstimate {
        let t = sample.tensors(&self.device.clone().inner());
        let out =
            self.estimator
                .valid()
                .forward(t.image, t.points.clone(), t.choose, t.class.clone());
        let loss = estimator_loss(
            &out,
            t.points,
            t.model_points.clone(),
            t.target,
            self.schedule.w,
            sample.symmetric,
        );
        FrozenEstimate {
            loss,
            embedding: out.embedding,
            class: t.class,
            model_points: t.model_points,
        }
    }

    /// The distance (metres) of one validation sample: the estimator's most confident
    /// hypothesis, refined `refine_iterations` times once the refiner trains. No autodiff.
    pub fn validate_sample(&self, sample: &PoseSample) -> f64 {
        let e = self.frozen_estimate(sample);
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

    /// Writes the networks and the optimiser state into `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        save_module(&self.estimator, &dir.join(ESTIMATOR_FILE))?;
        save_module(&self.refiner, &dir.join(REFINER_FILE))?;
        let path = dir.join(OPTIMIZER_FILE);
        self.optim
            .save(&path)
            .map_err(|e| TrainError::Invalid(format!("{}: {e:?}", path.display())))?;
        Ok(())
    }

    /// Restores what [`save`](Self::save) wrote, and the schedule state saved beside it.
    pub fn load(&mut self, dir: &Path, schedule: Schedule) -> Result<()> {
        self.step();
        self.estimator = load_module(self.estimator.clone(), &dir.join(ESTIMATOR_FILE))?.train();
        self.refiner = load_module(self.refiner.clone(), &dir.join(REFINER_FILE))?.train();
        let path = dir.join(OPTIMIZER_FILE);
        self.optim = adam(&self.config)
            .load(&path)
            .map_err(|e| TrainError::Invalid(format!("{}: {e:?}", path.display())))?;
        self.estimator_grads = GradientsAccumulator::new();
        self.refiner_grads = GradientsAccumulator::new();
        self.schedule = schedule;
        Ok(())
    }
}

/// The sum over the batch of each sample's estimator loss (plus `centroid_weight` times its
/// centroid term), `[1]`, and each sample's stats.
pub(crate) fn batch_loss(
    out: &PoseOutput,
    t: &PoseTensors,
    samples: &[PoseSample],
    w: f64,
    centroid_weight: f64,
) -> (Tensor<1>, Vec<SampleStats>) {
    let mut total: Option<Tensor<1>> = None;
    let mut stats = Vec::with_capacity(samples.len());
    for (i, sample) in samples.iter().enumerate() {
        let row = |x: &Tensor<3>| x.clone().slice(i..i + 1);
        let l = estimator_loss(
            &out.item(i),
            row(&t.points),
            row(&t.model_points),
            row(&t.target),
            w,
            sample.symmetric,
        );
        let loss = if centroid_weight > 0.0 {
            l.loss + l.centroid_m * centroid_weight
        } else {
            l.loss
        };
        stats.push(SampleStats {
            loss: scalar(loss.clone()),
            distance_m: scalar(l.distance_m),
        });
        total = Some(match total {
            Some(sum) => sum + loss,
            None => loss,
        });
    }
    (total.expect("batch_loss: no samples"), stats)
}

fn adam(config: &PoseTrainingConfig) -> ModuleOptimizer {
    crate::optim::adam(config.adam_epsilon as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::synthetic_batch as samples;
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
        let mut trainer = PoseTrainer::new(config, Device::flex().autodiff()).unwrap();
        assert_eq!(trainer.train_batch(&s).len(), 3);
        assert_eq!(trainer.pending, 3, "3 of 4: no step yet");
        trainer.train_batch(&s[..1]);
        assert_eq!(trainer.pending, 0, "the fourth sample steps");
    }
}
