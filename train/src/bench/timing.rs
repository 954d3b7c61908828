//! Timing the rows: [`run_train_bench`], the trainer's own per-sample figure, and the
//! instrumented copy of its step that splits it into forward / loss / backward / Adam.

use std::time::Instant;

use burn::optim::{AdamConfig, GradientsAccumulator, GradientsParams};
use burn::prelude::*;
use pam_infer::model::PoseNet;
use pam_infer::weights::named::trainable_params;

use super::config::{TrainBenchConfig, bench_accumulation, bench_training_config};
use super::report::{SplitTimes, TrainBenchReport, TrainBenchRow};
use super::synthetic::synthetic_sample;
use crate::data::PoseSample;
use crate::error::{Result, TrainError};
use crate::loss::estimator_loss;
use crate::pose::{PoseTrainer, PoseTrainingConfig};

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
