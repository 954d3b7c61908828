//! What a bench run measures: [`TrainBenchConfig`], the [`PamVariant`]s, and the training
//! config and accumulation each row runs with.

use burn::prelude::*;
use pam_infer::bench::NetSize;
use serde::Serialize;

use crate::data::SampleOptions;
use crate::pose::PoseTrainingConfig;

/// With or without the attention modules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PamVariant {
    /// DenseFusion's network, no attention (`pam-train pose --no-pam`).
    Base,
    /// PAM in Layout A with the config's reduction (r = 16).
    Pam,
}

/// What to measure.
#[derive(Debug, Clone)]
pub struct TrainBenchConfig {
    pub sizes: Vec<NetSize>,
    pub variants: Vec<PamVariant>,
    /// Points per sample, N (one row per value).
    pub points: Vec<usize>,
    /// Crop height and width in pixels, before the network's crop scale.
    pub crop_hw: [usize; 2],
    /// Model points per sample, M.
    pub model_points: usize,
    /// Object classes of the heads (LineMod: 13).
    pub num_objects: usize,
    /// Samples whose gradients are summed per Adam step (DenseFusion's batch size, 8).
    pub accumulation: usize,
    /// Samples per forward pass (`PoseTrainingConfig::batch_size`, all of one crop size here).
    /// Above 1 the accumulation becomes the smallest multiple of it that is at least
    /// `accumulation` and twice the batch, so that batches without an Adam step exist.
    pub batch_size: usize,
    /// Untimed samples first; the default, one accumulation cycle, makes Adam's moments exist.
    pub warmup: usize,
    /// Timed samples without an Adam step (the median is reported). At least one sample with
    /// a step is timed as well, after more samples if `repeats` ends before one.
    pub repeats: usize,
    /// Also time forward / loss / backward / Adam apart (a second pass per row).
    pub split: bool,
    pub seed: u64,
    /// An autodiff device; `None`: flex with autodiff (burn's default device without flex).
    pub device: Option<Device>,
    /// The backend's name in the report; `None`: `flex` for the default device, else the
    /// device's debug form.
    pub backend: Option<String>,
}

impl Default for TrainBenchConfig {
    fn default() -> Self {
        TrainBenchConfig {
            sizes: vec![NetSize::Full, NetSize::Cpu],
            variants: vec![PamVariant::Base, PamVariant::Pam],
            points: vec![500],
            crop_hw: [120, 160],
            model_points: 500,
            num_objects: 13,
            accumulation: 8,
            batch_size: 1,
            warmup: 8,
            repeats: 10,
            split: false,
            seed: 0,
            device: None,
            backend: None,
        }
    }
}

/// The accumulation a row runs with (see [`TrainBenchConfig::batch_size`]).
pub fn bench_accumulation(config: &TrainBenchConfig) -> usize {
    let b = config.batch_size;
    if b <= 1 {
        return config.accumulation;
    }
    config.accumulation.div_ceil(b).max(2) * b
}

/// The training config of one row: the size's estimator (PAM or not) and its refiner, samples
/// without augmentation (the trainer never sees it: the samples are made here).
pub fn bench_training_config(
    size: NetSize,
    variant: PamVariant,
    num_points: usize,
    config: &TrainBenchConfig,
) -> PoseTrainingConfig {
    let estimator = size.config(num_points, config.num_objects);
    let refiner = estimator.matching_refiner();
    let samples = SampleOptions {
        num_points,
        num_model_points: config.model_points,
        crop_scale: estimator.crop_scale,
        ..SampleOptions::linemod().without_augmentation()
    };
    let training = PoseTrainingConfig::new("bench".into(), estimator, refiner, samples)
        .with_accumulation(bench_accumulation(config))
        .with_batch_size(config.batch_size)
        .with_seed(config.seed);
    match variant {
        PamVariant::Base => training.without_pam(),
        PamVariant::Pam => training,
    }
}
