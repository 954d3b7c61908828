//! `pam-train classify-bench`: milliseconds per batch of PointNet and DGCNN, with and without
//! PAMs, for a forward pass (inference mode) and a training step (forward, loss, backward and
//! the preset's optimiser step), on synthetic clouds. Each number is the median of a few
//! repeats after untimed warm-up runs.

use std::time::Instant;

use burn::prelude::*;
use serde::Serialize;

use super::config::{ClassifierKind, ClassifyTrainingConfig};
use super::data::CloudBatch;
use super::synthetic::{SHAPES, SyntheticShapes};
use super::trainer::ClassifyTrainer;
use crate::data::seeds::derive_seed;
use crate::error::{Result, TrainError};
use pam_infer::model::classify::ClassifierConfig;

/// What to time.
#[derive(Debug, Clone)]
pub struct ClassifyBenchConfig {
    /// Clouds per batch (the originals: 32).
    pub batch: usize,
    /// Points per cloud (1024).
    pub points: usize,
    /// Classes of the networks (ModelNet40: 40).
    pub classes: usize,
    /// Timed runs per number (the median is reported).
    pub repeats: usize,
    /// Untimed runs first.
    pub warmup: usize,
    /// DGCNN's neighbours (`None`: its default 20; must not exceed `points`).
    pub dgcnn_k: Option<usize>,
    pub seed: u64,
    /// The device (default: burn's default device).
    pub device: Option<Device>,
}

impl Default for ClassifyBenchConfig {
    fn default() -> Self {
        ClassifyBenchConfig {
            batch: 32,
            points: 1024,
            classes: 40,
            repeats: 5,
            warmup: 1,
            dgcnn_k: None,
            seed: 0,
            device: None,
        }
    }
}

/// One network's timings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassifyBenchRow {
    /// `PointNet`, `PointNet+PAM`, `DGCNN`, `DGCNN+PAM`.
    pub network: String,
    pub pam: bool,
    /// Trained parameters (PyTorch's count: no BatchNorm running statistics).
    pub params: usize,
    /// Median forward pass per batch, inference mode (ms).
    pub forward_ms: f64,
    /// Median training step per batch: forward, loss, backward, optimiser (ms).
    pub train_ms: f64,
    /// Training clouds per second at that median.
    pub train_clouds_per_s: f64,
}

/// The benchmark's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassifyBenchReport {
    pub batch: usize,
    pub points: usize,
    pub repeats: usize,
    /// rayon's threads (set `RAYON_NUM_THREADS` to change them).
    pub threads: usize,
    pub rows: Vec<ClassifyBenchRow>,
}

impl ClassifyBenchReport {
    /// A table for the terminal.
    pub fn to_table(&self) -> String {
        let mut s = format!(
            "batch {} x {} points, median of {}, {} threads\n{:<14} {:>10} {:>12} {:>10} {:>10}\n",
            self.batch,
            self.points,
            self.repeats,
            self.threads,
            "network",
            "params",
            "forward ms",
            "train ms",
            "clouds/s"
        );
        for r in &self.rows {
            s += &format!(
                "{:<14} {:>10} {:>12.1} {:>10.1} {:>10.1}\n",
                r.network, r.params, r.forward_ms, r.train_ms, r.train_clouds_per_s
            );
        }
        s
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if !n.is_multiple_of(2) {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Runs `f` `warmup` times untimed, then `repeats` times; the median in milliseconds.
fn time_ms(warmup: usize, repeats: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..warmup {
        f();
    }
    let times = (0..repeats)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    median(times)
}

/// Times the four networks.
pub fn run_classify_bench(config: &ClassifyBenchConfig) -> Result<ClassifyBenchReport> {
    if config.batch < 2 || config.points == 0 || config.repeats == 0 || config.classes < 2 {
        return Err(TrainError::Invalid(format!(
            "classification bench: batch {} (at least 2), points {} (at least 1), repeats {} \
             (at least 1), classes {} (at least 2)",
            config.batch, config.points, config.repeats, config.classes
        )));
    }
    let device = config.device.clone().unwrap_or_default();
    let clouds: Vec<Vec<[f32; 3]>> = (0..config.batch)
        .map(|i| {
            SyntheticShapes::shape(
                i % SHAPES.len(),
                config.points,
                derive_seed(config.seed, &[i as u64]),
            )
        })
        .collect();
    let labels = (0..config.batch).map(|i| i % config.classes).collect();
    let batch = CloudBatch::new(&clouds, labels, config.points);

    let mut rows = Vec::new();
    for kind in [ClassifierKind::PointNet, ClassifierKind::Dgcnn] {
        for pam in [false, true] {
            let mut run = match kind {
                ClassifierKind::PointNet => ClassifyTrainingConfig::pointnet(config.classes, pam),
                ClassifierKind::Dgcnn => ClassifyTrainingConfig::dgcnn(config.classes, pam),
            }
            .with_points(config.points)
            .with_batch_size(config.batch)
            .with_seed(config.seed);
            if let (ClassifierConfig::Dgcnn(c), Some(k)) = (&mut run.classifier, config.dgcnn_k) {
                c.k = k;
            }
            run.validate(std::path::Path::new("classify-bench"), config.classes)?;
            let mut trainer = ClassifyTrainer::new(&run, config.seed, &device);
            let plain = device.clone().without_autodiff();
            let forward_ms = time_ms(config.warmup, config.repeats, || {
                let model = trainer.model().valid();
                model.forward(batch.tensor(&plain)).into_data();
            });
            let lr = run.learning_rate(1);
            let train_ms = time_ms(config.warmup, config.repeats, || {
                trainer.step(&batch, lr);
            });
            let name = match kind {
                ClassifierKind::PointNet => "PointNet",
                ClassifierKind::Dgcnn => "DGCNN",
            };
            rows.push(ClassifyBenchRow {
                network: if pam {
                    format!("{name}+PAM")
                } else {
                    name.into()
                },
                pam,
                params: trainer.model().param_counts().trainable,
                forward_ms,
                train_ms,
                train_clouds_per_s: config.batch as f64 / (train_ms / 1e3),
            });
        }
    }
    Ok(ClassifyBenchReport {
        batch: config.batch,
        points: config.points,
        repeats: config.repeats,
        threads: rayon::current_num_threads(),
        rows,
    })
}
