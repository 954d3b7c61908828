//! `pam-train bench`: the cost of one estimator training sample (forward, ADD loss, backward,
//! and the Adam step amortised over its `accumulation` samples) through [`PoseTrainer`], for
//! the base network and PAM (r = 16), on seeded synthetic samples. The weights and the data do
//! not change the cost, so no dataset is needed; the figure is what `pam-train pose` pays per
//! sample once the sample is prepared (sample preparation runs on the loader's threads).
//!
//! The timed figure is the trainer's own [`PoseTrainer::train_sample`], unchanged. The optional
//! split (forward / loss / backward / Adam) comes from a second, instrumented copy of the same
//! steps outside the trainer, since the trainer cannot be timed from inside; its sum is a
//! cross-check of the trainer's figure, not the figure itself.

use std::time::Instant;

use burn::optim::{AdamConfig, GradientsAccumulator, GradientsParams};
use burn::prelude::*;
use pam_infer::bench::NetSize;
use pam_infer::model::{PoseNet, PoseNetConfig};
use pam_infer::pipeline::PixelBox;
use pam_infer::weights::named::trainable_params;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use scenes::glam::{DQuat, DVec3};
use serde::Serialize;

use crate::data::{PoseSample, SampleOptions, SampleSource};
use crate::error::{Result, TrainError};
use crate::loss::estimator_loss;
use crate::pose::{PoseTrainer, PoseTrainingConfig};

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

/// Times of the instrumented copy of one training sample, medians in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SplitTimes {
    /// Uploading the sample and the estimator's forward pass (autodiff, training mode).
    pub forward_ms: f64,
    /// The estimator loss and its two scalars read back, as the trainer reads them.
    pub loss_ms: f64,
    /// `backward()` and adding the gradients to the accumulator.
    pub backward_ms: f64,
    /// One Adam step over the accumulated gradients (the trainers' [`crate::optim::FusedAdam`]).
    pub adam_step_ms: f64,
    /// The same step through burn's `Adam` (the same numbers), for comparison.
    pub burn_adam_step_ms: f64,
    /// `forward + loss + backward + adam_step / accumulation`.
    pub total_ms: f64,
}

/// One measured (size, variant, points).
#[derive(Debug, Clone, Serialize)]
pub struct TrainBenchRow {
    pub config: NetSize,
    pub pam: PamVariant,
    pub points: usize,
    /// The crop before the crop scale, `[H, W]` pixels.
    pub crop: [usize; 2],
    /// What the colour encoder sees, `[H, W]` pixels.
    pub network_hw: [usize; 2],
    /// `sample_ms + adam_step_ms / accumulation`.
    pub ms_per_sample: f64,
    /// Samples per forward pass.
    pub batch_size: usize,
    pub samples_per_second: f64,
    /// Median of the timed samples without an Adam step (of the batches' times over their
    /// size).
    pub sample_ms: f64,
    pub sample_ms_min: f64,
    pub sample_ms_max: f64,
    /// What a sample with a step costs more than one without (median over those timed).
    pub adam_step_ms: f64,
    pub accumulation: usize,
    /// Samples timed, with and without a step.
    pub timed_samples: usize,
    /// The estimator's trained parameters (PyTorch's count).
    pub params: usize,
    pub threads: usize,
    pub backend: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split: Option<SplitTimes>,
}

/// The whole report; `ms_per_sample` repeats the first row's.
#[derive(Debug, Clone, Serialize)]
pub struct TrainBenchReport {
    pub ms_per_sample: f64,
    pub backend: String,
    pub threads: usize,
    pub rows: Vec<TrainBenchRow>,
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

/// Three [`synthetic_sample`]s (40x80 crops, 30 model points, seeds 0-2), the second of a
/// symmetric object: the trainers' tests' batch.
#[cfg(test)]
pub(crate) fn synthetic_batch(net: &PoseNetConfig) -> Vec<PoseSample> {
    (0..3)
        .map(|seed| {
            let mut s = synthetic_sample(net, [40, 80], 30, seed);
            s.symmetric = seed == 1;
            s
        })
        .collect()
}

/// A random training sample for `net`, from `seed`: a `crop_hw` crop of normalised colour
/// (standard normal values), N distinct crop pixels (with repeats only when N exceeds the
/// crop), a cloud 75-85 cm in front of the camera, M model points in a 10 cm cube and their
/// image under a random rotation and a translation of 80 cm along z, metres; an asymmetric
/// object of class 0.
pub fn synthetic_sample(
    net: &PoseNetConfig,
    crop_hw: [usize; 2],
    model_points: usize,
    seed: u64,
) -> PoseSample {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let [h, w] = crop_hw;
    let n = net.num_points;
    let mut choose: Vec<u32> = if n <= h * w {
        rand::seq::index::sample(&mut rng, h * w, n)
            .into_iter()
            .map(|c| c as u32)
            .collect()
    } else {
        (0..n)
            .map(|_| rng.random_range(0..(h * w) as u32))
            .collect()
    };
    choose.sort_unstable();
    // The mapping of pam-infer's `network_crop`: the scaled pixel each point falls in.
    let sh = ((h as f64 * net.crop_scale).round() as usize).max(1);
    let sw = ((w as f64 * net.crop_scale).round() as usize).max(1);
    let network_choose = choose
        .iter()
        .map(|&c| {
            let (r, col) = (c as usize / w, c as usize % w);
            let r2 = ((r as f64 * net.crop_scale) as usize).min(sh - 1);
            let c2 = ((col as f64 * net.crop_scale) as usize).min(sw - 1);
            (r2 * sw + c2) as u32
        })
        .collect();
    let image = (0..3 * sh * sw)
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    let points_m = (0..n)
        .map(|_| {
            [
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                rng.random_range(0.75..0.85),
            ]
        })
        .collect();
    let model_points_m: Vec<[f32; 3]> = (0..model_points)
        .map(|_| [(); 3].map(|_| rng.random_range(-0.05..0.05)))
        .collect();
    let q: [f64; 4] = [(); 4].map(|_| StandardNormal.sample(&mut rng));
    let rotation = DQuat::from_xyzw(q[0], q[1], q[2], q[3]).normalize();
    let t_m = DVec3::new(0.0, 0.0, 0.8);
    let target_m = model_points_m
        .iter()
        .map(|m| {
            let p = rotation * DVec3::from(m.map(f64::from)) + t_m;
            p.as_vec3().to_array()
        })
        .collect();
    PoseSample {
        image,
        image_hw: [sh, sw],
        network_choose,
        crop: PixelBox::new(0, h as u32, 0, w as u32),
        choose,
        points_m,
        model_points_m,
        target_m,
        translation_noise_m: [0.0; 3],
        class: 0,
        symmetric: false,
        obj_id: 1,
        source: SampleSource {
            frame: format!("synthetic (seed {seed})"),
            instance: 0,
        },
    }
}

/// Distinct samples per row, cycled: the cost does not depend on them, but the inputs vary.
const SAMPLES_PER_ROW: u64 = 4;

/// What [`default_device`] is called in the report.
const DEFAULT_BACKEND: &str = if cfg!(feature = "flex") {
    "flex"
} else {
    "default"
};

fn default_device() -> Device {
    pam_infer::backend::cpu().autodiff()
}

fn sync(device: &Device) -> Result<()> {
    device
        .sync()
        .map_err(|e| TrainError::Invalid(format!("bench: the device failed to finish: {e:?}")))
}

fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// The median of a non-empty list (the upper one of the middle two).
fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs every (size, variant, points) row.
pub fn run_train_bench(config: &TrainBenchConfig) -> Result<TrainBenchReport> {
    if config.repeats == 0
        || config.accumulation == 0
        || config.model_points == 0
        || config.batch_size == 0
    {
        return Err(TrainError::Invalid(
            "bench: repeats, accumulation, batch size and model_points: expected at least 1".into(),
        ));
    }
    if config.split && config.batch_size > 1 {
        return Err(TrainError::Invalid(
            "bench: --split times samples one by one; leave out --batch-size".into(),
        ));
    }
    let backend = match (&config.backend, &config.device) {
        (Some(name), _) => name.clone(),
        (None, Some(device)) => format!("{device:?}"),
        (None, None) => DEFAULT_BACKEND.to_string(),
    };
    let device = config.device.clone().unwrap_or_else(default_device);
    let threads = rayon::current_num_threads();
    let mut rows = Vec::new();
    for &size in &config.sizes {
        for &n in &config.points {
            for &variant in &config.variants {
                let training = bench_training_config(size, variant, n, config);
                let samples: Vec<PoseSample> = (0..SAMPLES_PER_ROW)
                    .map(|i| {
                        let seed = crate::data::seeds::derive_seed(config.seed, &[0xbe, i]);
                        synthetic_sample(
                            &training.estimator,
                            config.crop_hw,
                            config.model_points,
                            seed,
                        )
                    })
                    .collect();
                let t = time_trainer(&training, &samples, config, device.clone())?;
                let split = match config.split {
                    true => Some(time_split(&training, &samples, config, &device)?),
                    false => None,
                };
                let accumulation = bench_accumulation(config);
                let ms_per_sample = t.sample_ms + t.adam_step_ms / accumulation as f64;
                rows.push(TrainBenchRow {
                    config: size,
                    pam: variant,
                    points: n,
                    crop: config.crop_hw,
                    network_hw: samples[0].image_hw,
                    ms_per_sample,
                    batch_size: config.batch_size,
                    samples_per_second: 1e3 / ms_per_sample,
                    sample_ms: t.sample_ms,
                    sample_ms_min: t.sample_ms_min,
                    sample_ms_max: t.sample_ms_max,
                    adam_step_ms: t.adam_step_ms,
                    accumulation,
                    timed_samples: t.timed_samples,
                    params: t.params,
                    threads,
                    backend: backend.clone(),
                    split,
                });
            }
        }
    }
    Ok(TrainBenchReport {
        ms_per_sample: rows.first().map_or(0.0, |r| r.ms_per_sample),
        backend,
        threads,
        rows,
    })
}

/// What [`time_trainer`] measured, milliseconds.
struct TrainerTimes {
    sample_ms: f64,
    sample_ms_min: f64,
    sample_ms_max: f64,
    adam_step_ms: f64,
    timed_samples: usize,
    params: usize,
}

/// The trainer's figure. The trainer steps inside the batch that completes an accumulation
/// cycle, so those batches are timed apart and the step's cost is their excess.
fn time_trainer(
    training: &PoseTrainingConfig,
    samples: &[PoseSample],
    config: &TrainBenchConfig,
    device: Device,
) -> Result<TrainerTimes> {
    let b = training.batch_size;
    let mut trainer = PoseTrainer::new(training.clone(), device)?;
    let params = trainable_params(&trainer.estimator());
    let (mut plain, mut stepped) = (Vec::new(), Vec::new());
    let mut i = 0;
    while plain.len() < config.repeats || stepped.is_empty() {
        let batch: Vec<PoseSample> = (0..b)
            .map(|k| samples[(i * b + k) % samples.len()].clone())
            .collect();
        let start = Instant::now();
        std::hint::black_box(trainer.train_batch(&batch));
        sync(trainer.device())?;
        let ms = ms_since(start);
        if i * b >= config.warmup {
            if trainer.pending_samples() == 0 {
                stepped.push(ms);
            } else {
                plain.push(ms);
            }
        }
        i += 1;
    }
    let per_sample: Vec<f64> = plain.iter().map(|ms| ms / b as f64).collect();
    Ok(TrainerTimes {
        sample_ms: median(&per_sample),
        sample_ms_min: per_sample.iter().copied().fold(f64::INFINITY, f64::min),
        sample_ms_max: per_sample.iter().copied().fold(0.0, f64::max),
        adam_step_ms: (median(&stepped) - median(&plain)).max(0.0),
        timed_samples: (plain.len() + stepped.len()) * b,
        params,
    })
}

/// The trainer's estimator step, copied with a clock between its parts (see the module doc).
fn time_split(
    training: &PoseTrainingConfig,
    samples: &[PoseSample],
    config: &TrainBenchConfig,
    device: &Device,
) -> Result<SplitTimes> {
    let acc = config.accumulation;
    device.seed(training.seed);
    let mut estimator: PoseNet = training.estimator.init(device);
    // The steps alternate between the trainers' Adam and burn's, each keeping its own state;
    // each one's first step (no state yet) is not timed.
    let epsilon = training.adam_epsilon as f32;
    let mut optims = [
        crate::optim::adam(epsilon),
        AdamConfig::new().with_epsilon(epsilon).init(),
    ];
    let mut grads_acc = GradientsAccumulator::<PoseNet>::new();
    let [mut forward, mut loss, mut backward, mut step, mut burn_step] =
        [(); 5].map(|_| Vec::new());
    let mut pending = 0;
    let mut steps_done = 0;
    let mut i = 0;
    while forward.len() < config.repeats || burn_step.is_empty() {
        let timed = i >= config.warmup;
        let sample = &samples[i % samples.len()];
        let start = Instant::now();
        let t = sample.tensors(device);
        let out = estimator.forward(t.image, t.points.clone(), t.choose, t.class);
        sync(device)?;
        let forward_ms = ms_since(start);
        let start = Instant::now();
        let l = estimator_loss(
            &out,
            t.points,
            t.model_points,
            t.target,
            training.w,
            sample.symmetric,
        );
        std::hint::black_box(l.loss.clone().into_scalar::<f32>());
        std::hint::black_box(l.distance_m.into_scalar::<f32>());
        let loss_ms = ms_since(start);
        let start = Instant::now();
        let grads = GradientsParams::from_grads(l.loss.backward(), &estimator);
        grads_acc.accumulate(&estimator, grads);
        sync(device)?;
        let backward_ms = ms_since(start);
        pending += 1;
        if pending == acc {
            let which = steps_done % 2;
            let start = Instant::now();
            estimator = optims[which].step(training.learning_rate, estimator, grads_acc.grads());
            sync(device)?;
            if timed && steps_done >= 2 {
                [&mut step, &mut burn_step][which].push(ms_since(start));
            }
            steps_done += 1;
            pending = 0;
        }
        if timed {
            forward.push(forward_ms);
            loss.push(loss_ms);
            backward.push(backward_ms);
        }
        i += 1;
    }
    let [
        forward_ms,
        loss_ms,
        backward_ms,
        adam_step_ms,
        burn_adam_step_ms,
    ] = [&forward, &loss, &backward, &step, &burn_step].map(|v| median(v));
    Ok(SplitTimes {
        forward_ms,
        loss_ms,
        backward_ms,
        adam_step_ms,
        burn_adam_step_ms,
        total_ms: forward_ms + loss_ms + backward_ms + adam_step_ms / acc as f64,
    })
}

impl TrainBenchReport {
    /// PAM's ms per sample over the base's, for a size and point count measured both ways.
    pub fn pam_ratio(&self, size: NetSize, points: usize) -> Option<f64> {
        let find = |v: PamVariant| {
            self.rows
                .iter()
                .find(|r| r.config == size && r.points == points && r.pam == v)
                .map(|r| r.ms_per_sample)
        };
        Some(find(PamVariant::Pam)? / find(PamVariant::Base)?)
    }

    /// Markdown tables: the rows, the PAM/base ratios, and the splits where measured.
    pub fn to_table(&self) -> String {
        let Some(first) = self.rows.first() else {
            return format!("backend {}: nothing measured\n", self.backend);
        };
        let mut s = format!(
            "backend {}, {} threads, batches of {}; one estimator training sample (forward, \
             ADD loss, backward) plus the Adam step / {}\n\n\
             | config | PAM | points | crop (network input) | ms/sample | samples/s | sample \
             (min-max) | Adam step | params |\n\
             |---|---|---|---|---|---|---|---|---|\n",
            self.backend, self.threads, first.batch_size, first.accumulation
        );
        for r in &self.rows {
            s += &format!(
                "| {:?} | {:?} | {} | {}x{} ({}x{}) | {:.1} | {:.2} | {:.1} ({:.1}-{:.1}) | {:.1} \
                 | {:.2} M |\n",
                r.config,
                r.pam,
                r.points,
                r.crop[0],
                r.crop[1],
                r.network_hw[0],
                r.network_hw[1],
                r.ms_per_sample,
                r.samples_per_second,
                r.sample_ms,
                r.sample_ms_min,
                r.sample_ms_max,
                r.adam_step_ms,
                r.params as f64 / 1e6
            );
        }
        let mut ratios = String::new();
        for r in self.rows.iter().filter(|r| r.pam == PamVariant::Base) {
            if let Some(x) = self.pam_ratio(r.config, r.points) {
                ratios += &format!("| {:?} | {} | {x:.3} |\n", r.config, r.points);
            }
        }
        if !ratios.is_empty() {
            s += "\n| config | points | PAM / base |\n|---|---|---|\n";
            s += &ratios;
        }
        if self.rows.iter().any(|r| r.split.is_some()) {
            s += "\nSplit (an instrumented copy of the trainer's step, medians in ms):\n\n\
                  | config | PAM | points | forward | loss | backward | Adam step | burn's Adam \
                  step | sum |\n\
                  |---|---|---|---|---|---|---|---|---|\n";
            for r in &self.rows {
                if let Some(p) = &r.split {
                    s += &format!(
                        "| {:?} | {:?} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |\n",
                        r.config,
                        r.pam,
                        r.points,
                        p.forward_ms,
                        p.loss_ms,
                        p.backward_ms,
                        p.adam_step_ms,
                        p.burn_adam_step_ms,
                        p.total_ms
                    );
                }
            }
        }
        s
    }
}
