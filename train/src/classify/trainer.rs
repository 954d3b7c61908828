//! One classifier being trained: its optimiser steps on batches, its evaluation on a split,
//! and its checkpoint (network, optimiser) in a folder.

use std::path::Path;

use burn::optim::decay::WeightDecayConfig;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{GradientsParams, ModuleOptimizer, SgdConfig};
use burn::prelude::*;
use pam_infer::model::classify::Classifier;
use pam_infer::weights::native::{load_module, save_module};

use super::config::{ClassifyTrainingConfig, OptimizerConfig};
use super::data::{ClassSamples, CloudBatch, load_batch};
use super::loss::smoothed_cross_entropy;
use crate::error::Result;
use crate::optim_state;
use crate::param_ids::with_path_ids;
use crate::scores::{Confusion, Evaluation, StepStats};

/// The salt of the network's parameter ids (see [`with_path_ids`]).
pub const CLASSIFIER_SALT: &str = "classifier";
/// The network in a checkpoint or weights folder (safetensors, tensors named by path).
pub const CLASSIFIER_FILE: &str = "classifier.safetensors";
pub use crate::optim_state::OPTIMIZER_FILE;

/// The network being trained and its optimiser.
pub struct ClassifyTrainer {
    config: ClassifyTrainingConfig,
    model: Classifier,
    optim: ModuleOptimizer,
    /// The autodiff device training runs on.
    device: Device,
}

/// The optimiser of `config` (a fresh state).
pub fn optimizer(config: &OptimizerConfig) -> ModuleOptimizer {
    let decay = |p: f32| (p > 0.0).then(|| WeightDecayConfig::new(p));
    match *config {
        OptimizerConfig::Adam {
            beta_1,
            beta_2,
            epsilon,
            weight_decay,
            ..
        } => crate::optim::FusedAdam {
            beta_1,
            beta_2,
            epsilon,
            weight_decay: weight_decay.max(0.0),
        }
        .init(),
        OptimizerConfig::Sgd {
            momentum,
            dampening,
            nesterov,
            weight_decay,
            ..
        } => SgdConfig::new()
            .with_momentum(Some(
                MomentumConfig::new()
                    .with_momentum(momentum)
                    .with_dampening(dampening)
                    .with_nesterov(nesterov),
            ))
            .with_weight_decay(decay(weight_decay))
            .init(),
    }
}

impl ClassifyTrainer {
    /// A freshly initialised network on `device` (its autodiff twin is used), with burn's
    /// generator seeded by `init_seed` first: the same seed gives the same weights.
    pub fn new(config: &ClassifyTrainingConfig, init_seed: u64, device: &Device) -> Self {
        let device = device.clone().autodiff();
        device.seed(init_seed);
        let model = with_path_ids(config.classifier.init(&device), CLASSIFIER_SALT);
        ClassifyTrainer {
            config: config.clone(),
            model,
            optim: optimizer(&config.optimizer),
            device,
        }
    }

    /// The network and optimiser of a checkpoint folder written by [`ClassifyTrainer::save`].
    pub fn load(config: &ClassifyTrainingConfig, dir: &Path, device: &Device) -> Result<Self> {
        let device = device.clone().autodiff();
        let model = with_path_ids(config.classifier.init(&device), CLASSIFIER_SALT);
        // Loaded tensors are plain values; `train()` makes them parameters again.
        let model = load_module(model, &dir.join(CLASSIFIER_FILE))?.train();
        let optim = optim_state::load(
            optimizer(&config.optimizer),
            dir,
            "a classification checkpoint",
        )?;
        Ok(ClassifyTrainer {
            config: config.clone(),
            model,
            optim,
            device,
        })
    }

    /// Writes the network (`classifier.safetensors`) and the optimiser (`optimizer.bpk`) into
    /// `dir`, each file atomically.
    pub fn save(&self, dir: &Path) -> Result<()> {
        save_module(&self.model.valid(), &dir.join(CLASSIFIER_FILE))?;
        optim_state::save(&self.optim, dir)
    }

    /// The network (training mode, on the autodiff device).
    pub fn model(&self) -> &Classifier {
        &self.model
    }

    /// The autodiff device training runs on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// One optimiser step at `learning_rate` on the batch's loss: the (smoothed) cross-entropy
    /// plus the network's regulariser (PointNet's feature transform). Returns the loss and
    /// accuracy before the step.
    pub fn step(&mut self, batch: &CloudBatch, learning_rate: f64) -> StepStats {
        assert!(
            batch.len() > 1,
            "BatchNorm needs more than one cloud per step"
        );
        let out = self.model.forward_train(batch.tensor(&self.device));
        let predicted = argmax_rows(out.logits.clone().detach());
        let ce = smoothed_cross_entropy(out.logits, &batch.labels, self.config.label_smoothing);
        let loss = match out.regulariser {
            Some(reg) => ce + reg,
            None => ce,
        };
        let mean = f64::from(loss.clone().detach().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.backward(), &self.model);
        let model = self.model.clone();
        self.model = self.optim.step(learning_rate, model, grads);
        let correct = predicted
            .iter()
            .zip(&batch.labels)
            .filter(|(p, l)| p == l)
            .count();
        StepStats {
            loss_sum: mean * batch.len() as f64,
            samples: batch.len() as u64,
            correct: correct as u64,
        }
    }

    /// Cross-entropy and confusion of the network (inference mode: BatchNorm on its running
    /// statistics, no dropout, no graph) on every cloud of `samples`, `batch_size` at a time,
    /// the last partial batch included.
    pub fn evaluate(&self, samples: &dyn ClassSamples) -> Result<Evaluation> {
        evaluate(
            &self.model,
            samples,
            self.config.batch_size,
            self.config.points,
            &self.device.clone().without_autodiff(),
        )
    }
}

/// The highest-logit class of each row of `logits [B, C]`.
pub fn argmax_rows(logits: Tensor<2>) -> Vec<usize> {
    logits
        .argmax(1)
        .into_data()
        .iter::<i64>()
        .map(|c| c as usize)
        .collect()
}

/// Cross-entropy and confusion of `model` in inference mode on every cloud of `samples`
/// (`points` each, `batch` at a time), on `device`.
pub fn evaluate(
    model: &Classifier,
    samples: &dyn ClassSamples,
    batch: usize,
    points: usize,
    device: &Device,
) -> Result<Evaluation> {
    let model = model.valid();
    let mut confusion = Confusion::new(samples.class_count());
    let mut ce_sum = 0.0;
    let ids: Vec<usize> = (0..samples.len()).collect();
    for chunk in ids.chunks(batch.max(1)) {
        let b = load_batch(samples, chunk, points, None)?;
        let logits = model.forward(b.tensor(device));
        let ce = smoothed_cross_entropy(logits.clone(), &b.labels, 0.0);
        ce_sum += f64::from(ce.into_scalar::<f32>()) * b.len() as f64;
        confusion.add_all(&b.labels, &argmax_rows(logits));
    }
    Ok(Evaluation { ce_sum, confusion })
}
