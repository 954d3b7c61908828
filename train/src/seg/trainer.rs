//! One segmentation network being trained: its optimiser steps on batches of samples, its
//! validation scores, and its checkpoint (network, optimiser) in a folder.

use std::path::Path;

use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use pam_infer::model::segnet::SegNet;
use pam_infer::weights::native::{SEGMENTATION_FILE, load_module, save_module};

use super::config::SegTrainingConfig;
use super::data::{SegSample, to_batches};
use super::loss::{cross_entropy_sum, weighted_cross_entropy_sums};
use crate::error::Result;
use crate::optim_state;
use crate::param_ids::with_path_ids;
use crate::scores::{Confusion, Evaluation, StepStats};

/// The salt of the network's parameter ids (see [`with_path_ids`]).
pub const SEGMENTATION_SALT: &str = "segmentation";
pub use crate::optim_state::OPTIMIZER_FILE;

/// The network being trained and its Adam state.
pub struct SegTrainer {
    config: SegTrainingConfig,
    model: SegNet,
    optim: ModuleOptimizer,
    /// The autodiff device training runs on.
    device: Device,
    /// Per-label loss weights (`[C]`); `None` weighs every pixel alike.
    class_weights: Option<Tensor<1>>,
}

fn adam(config: &SegTrainingConfig) -> ModuleOptimizer {
    crate::optim::adam(config.adam_epsilon)
}

impl SegTrainer {
    /// A freshly initialised network on `device` (its autodiff twin is used), with burn's
    /// generator seeded by `init_seed` first: the same seed gives the same weights.
    pub fn new(config: &SegTrainingConfig, init_seed: u64, device: &Device) -> Self {
        let device = device.clone().autodiff();
        device.seed(init_seed);
        let model = with_path_ids(config.segnet.init(&device), SEGMENTATION_SALT);
        SegTrainer {
            config: config.clone(),
            model,
            optim: adam(config),
            device,
            class_weights: None,
        }
    }

    /// Weighs each label's cross-entropy terms by `weights` (one per label, background first).
    pub fn with_class_weights(mut self, weights: &[f32]) -> Self {
        self.class_weights = Some(Tensor::<1>::from_floats(weights, &self.device));
        self
    }

    /// The network and optimiser of a checkpoint folder written by [`SegTrainer::save`].
    pub fn load(config: &SegTrainingConfig, dir: &Path, device: &Device) -> Result<Self> {
        let device = device.clone().autodiff();
        let model = with_path_ids(config.segnet.init(&device), SEGMENTATION_SALT);
        // Loaded tensors are plain values; `train()` makes them parameters with gradients
        // again, as they were configured.
        let model = load_module(model, &dir.join(SEGMENTATION_FILE))?.train();
        let optim = optim_state::load(adam(config), dir, "a segmentation checkpoint")?;
        Ok(SegTrainer {
            config: config.clone(),
            model,
            optim,
            device,
            class_weights: None,
        })
    }

    /// Writes the network (`segmentation.safetensors`) and the optimiser (`optimizer.bpk`)
    /// into `dir`, each file atomically.
    pub fn save(&self, dir: &Path) -> Result<()> {
        save_module(&self.model.valid(), &dir.join(SEGMENTATION_FILE))?;
        optim_state::save(&self.optim, dir)
    }

    /// The network (training mode, on the autodiff device).
    pub fn model(&self) -> &SegNet {
        &self.model
    }

    /// The autodiff device training runs on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// One Adam step at `learning_rate` on the mean cross-entropy over every pixel of `samples`
    /// (one batch; see [`SegTrainingConfig::batch_size`] for images of several sizes). Returns
    /// the loss and accuracy before the step.
    pub fn step(&mut self, samples: &[SegSample], learning_rate: f64) -> StepStats {
        assert!(!samples.is_empty(), "a step needs at least one sample");
        let batches = to_batches(samples, &self.device);
        let pixels: usize = batches.iter().map(|b| b.pixels()).sum();
        let mut total: Option<Tensor<1>> = None;
        // With class weights: the weight sum, and the plain sum for the reported loss.
        let mut weight_total: Option<Tensor<1>> = None;
        let mut plain_total = 0.0f64;
        let mut correct = 0u64;
        for batch in batches {
            let (w, h) = batch.size;
            let logits =
                self.model
                    .forward(batch.images)
                    .slice(s![.., .., 0..h as usize, 0..w as usize]);
            correct += count_correct(logits.clone().detach(), batch.labels.clone());
            let add = |sum: Option<Tensor<1>>, x: Tensor<1>| {
                Some(match sum {
                    Some(t) => t + x,
                    None => x,
                })
            };
            match &self.class_weights {
                None => total = add(total, cross_entropy_sum(logits, batch.labels)),
                Some(weights) => {
                    let (weighted, n, plain) =
                        weighted_cross_entropy_sums(logits, batch.labels, weights);
                    plain_total += f64::from(plain.detach().into_scalar::<f32>());
                    total = add(total, weighted);
                    weight_total = add(weight_total, n);
                }
            }
        }
        let total = total.expect("at least one batch");
        let (loss, mean) = match weight_total {
            None => {
                let loss = total / pixels as f32;
                let mean = f64::from(loss.clone().detach().into_scalar::<f32>());
                (loss, mean)
            }
            Some(n) => (total / n.detach(), plain_total / pixels as f64),
        };
        let grads = GradientsParams::from_grads(loss.backward(), &self.model);
        let model = self.model.clone();
        self.model = self.optim.step(learning_rate, model, grads);
        StepStats {
            loss_sum: mean * pixels as f64,
            samples: pixels as u64,
            correct,
        }
    }

    /// Cross-entropy and confusion of the network (inference mode: BatchNorm on its running
    /// statistics, no graph) on `samples`, `batch_size` images at a time.
    pub fn evaluate(&self, samples: &[SegSample]) -> Evaluation {
        evaluate(
            &self.model,
            samples,
            self.config.batch_size,
            &self.device.clone().without_autodiff(),
        )
    }
}

/// Pixels of `logits` `[n, C, H, W]` whose highest class is `labels` `[n, H, W]`.
fn count_correct(logits: Tensor<4>, labels: Tensor<3, Int>) -> u64 {
    let right = logits
        .argmax(1)
        .equal(labels.unsqueeze_dim::<4>(1))
        .int()
        .sum()
        .into_scalar::<i64>();
    right as u64
}

/// Cross-entropy and confusion of `model` in inference mode on `samples`, `batch` images at a
/// time, on `device`.
pub fn evaluate(
    model: &SegNet,
    samples: &[SegSample],
    batch: usize,
    device: &Device,
) -> Evaluation {
    let model = model.valid();
    let mut confusion = Confusion::new(model.num_classes());
    let mut ce_sum = 0.0;
    for chunk in samples.chunks(batch.max(1)) {
        for b in to_batches(chunk, device) {
            let (w, h) = b.size;
            let logits = model
                .forward(b.images)
                .slice(s![.., .., 0..h as usize, 0..w as usize]);
            let truth: Vec<i64> = b.labels.clone().into_data().iter::<i64>().collect();
            ce_sum += f64::from(cross_entropy_sum(logits.clone(), b.labels).into_scalar::<f32>());
            let predicted: Vec<i64> = logits.argmax(1).into_data().iter::<i64>().collect();
            confusion.add_all(&truth, &predicted);
        }
    }
    Evaluation { ce_sum, confusion }
}
