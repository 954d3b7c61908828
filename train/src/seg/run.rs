//! A segmentation training run: the [`Task`] the learner runs, epochs over a seeded shuffle
//! of frames, validation cross-entropy and IoU after each, the network with the lowest
//! validation cross-entropy (as DenseFusion keeps it) exported to `best/`, and `--resume`.
//!
//! Resuming continues exactly: epoch `e` depends only on the checkpoint of epoch `e - 1` and
//! on streams seeded by `(seed, e)` (the frame order, each sample's augmentation, burn's own
//! generator), so N epochs in one go and N - 1 then a resume give the same network.

use std::path::Path;

use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use burn::prelude::*;

use super::balance::median_frequency_weights;
use super::config::SegTrainingConfig;
use super::data::{
    SegFrames, SegSample, Stream, augment, epoch_order, frame_sample, random_crop, stream_rng,
    stream_seed, validation_subset,
};
use super::labels::ClassMap;
use super::summary::{SegEpochMetrics, SegRunSummary};
use super::trainer::{SegTrainer, evaluate};
use super::weights_folder::{SEG_EXPORT_FORMAT, SegExport, write_export};
use crate::error::{Result, TrainError};
use crate::learner::{EpochTiming, Task, check_recorded, fit, open_run};
use crate::run_dir::CONFIG_FILE;
use crate::scores::{Confusion, Evaluation, StepStats};

pub use crate::learner::BEST_DIR;

/// What a checkpoint records besides the epoch and the tensors.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SegRecord {
    /// The run's objects, class order.
    objects: Vec<u32>,
    best_epoch: Option<usize>,
    best_val_ce: Option<f64>,
    history: Vec<SegEpochMetrics>,
}

/// Trains the segmentation network on the BOP split `train_split`, validating on
/// `val_split`, for `objects` (BOP ids, class order) into the run folder `out`. With `resume`,
/// continues the run in `out` from its newest checkpoint (the config must be the one it was
/// started with, except `epochs`, which may grow). Runs on `device` (its autodiff twin).
pub fn run_seg_training(
    config: &SegTrainingConfig,
    train_split: &Path,
    val_split: &Path,
    objects: &[u32],
    out: &Path,
    resume: bool,
    device: &Device,
) -> Result<SegRunSummary> {
    let train = SegFrames::open_bop(train_split)?;
    let val = SegFrames::open_bop(val_split)?;
    run_seg_training_on(config, &train, &val, objects, out, resume, device)
}

/// [`run_seg_training`] on frames already opened.
pub fn run_seg_training_on(
    config: &SegTrainingConfig,
    train: &SegFrames,
    val: &SegFrames,
    objects: &[u32],
    out: &Path,
    resume: bool,
    device: &Device,
) -> Result<SegRunSummary> {
    let classes = ClassMap::new(objects)?;
    config.validate(&out.join(CONFIG_FILE), classes.len())?;
    let (run, resumed) =
        open_run::<_, SegRecord>(out, config, resume, SegTrainingConfig::upgrade_json)?;
    let (first, trainer, record) = match resumed {
        Some((epoch, dir, record)) => {
            check_recorded(&dir, "objects", &record.objects, &objects.to_vec())?;
            (epoch + 1, SegTrainer::load(config, &dir, device)?, record)
        }
        None => {
            let init = stream_seed(config.seed, Stream::Device, 0, 0);
            let record = SegRecord {
                objects: objects.to_vec(),
                best_epoch: None,
                best_val_ce: None,
                history: Vec::new(),
            };
            (1, SegTrainer::new(config, init, device), record)
        }
    };
    let trainer = if config.balance_classes {
        let (pixels, images, image_pixels) = train.label_pixels(&classes)?;
        let weights = median_frequency_weights(&pixels, &images, image_pixels);
        tracing::info!("class weights (median frequency balancing, background first): {weights:?}");
        trainer.with_class_weights(&weights)
    } else {
        trainer
    };
    let mut task = SegTask {
        config,
        train,
        val,
        val_ids: validation_subset(val.len(), config.val_samples, config.seed),
        classes,
        trainer,
        record,
    };
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    fit(&mut task, &run, first, config.epochs, progress)?;

    let record = task.record;
    let summary = SegRunSummary {
        epochs: record.history,
        best_epoch: record.best_epoch,
        best_dir: record
            .best_epoch
            .map(|_| run.weights_dir(BEST_DIR))
            .unwrap_or_default(),
        objects: objects.to_vec(),
    };
    eprintln!("{summary}");
    Ok(summary)
}

/// Segmentation as a learner task.
struct SegTask<'a> {
    config: &'a SegTrainingConfig,
    train: &'a SegFrames,
    val: &'a SegFrames,
    /// The validation frames scored after every epoch.
    val_ids: Vec<usize>,
    classes: ClassMap,
    trainer: SegTrainer,
    record: SegRecord,
}

/// An epoch's training figures.
struct SegTrained {
    stats: StepStats,
    images: usize,
    /// The learning rate of the epoch's last step.
    learning_rate: f64,
}

impl Task for SegTask<'_> {
    type State = SegRecord;
    type Trained = SegTrained;
    type Validated = Evaluation;
    type Metrics = SegEpochMetrics;

    fn label(&self, epoch: usize) -> String {
        format!("seg epoch {epoch}/{}", self.config.epochs)
    }

    fn epoch_len(&self, epoch: usize) -> u64 {
        let c = self.config;
        epoch_order(self.train.len(), c.samples_per_epoch, c.seed, epoch).len() as u64
    }

    fn train_epoch(&mut self, epoch: usize, bar: &ProgressBar) -> Result<SegTrained> {
        let config = self.config;
        let started = std::time::Instant::now();
        self.trainer
            .device()
            .seed(stream_seed(config.seed, Stream::Device, epoch as u64, 0));
        let order = epoch_order(
            self.train.len(),
            config.samples_per_epoch,
            config.seed,
            epoch,
        );
        // Every epoch visits as many images, so the run's images so far follow from the epoch.
        let total = config.epochs * order.len();
        let before = (epoch - 1) * order.len();
        let mut learning_rate = config.learning_rate;
        let mut stats = StepStats::default();
        for (b, chunk) in order.chunks(config.batch_size).enumerate() {
            let first = b * config.batch_size;
            let samples = chunk
                .par_iter()
                .enumerate()
                .map(|(j, &i)| {
                    let frame = self.train.frame(i)?;
                    let mut sample = frame_sample(&frame, &self.classes, config.image_scale)?;
                    let pos = (first + j) as u64;
                    if let Some(size) = config.train_crop {
                        let mut rng = stream_rng(config.seed, Stream::Crop, epoch as u64, pos);
                        sample = random_crop(&sample, size, &mut rng);
                    }
                    let mut rng = stream_rng(config.seed, Stream::Augment, epoch as u64, pos);
                    augment(&mut sample, &config.augment, &mut rng);
                    Ok(sample)
                })
                .collect::<Result<Vec<SegSample>>>()?;
            learning_rate = config.learning_rate_at(before + first, total);
            stats.add(self.trainer.step(&samples, learning_rate));
            bar.inc(chunk.len() as u64);
            let rate = (first + chunk.len()) as f64 / started.elapsed().as_secs_f64();
            bar.set_message(format!(
                "CE {:.4}  acc {:.3}  {rate:.2} img/s",
                stats.mean_loss(),
                stats.accuracy()
            ));
        }
        Ok(SegTrained {
            stats,
            images: order.len(),
            learning_rate,
        })
    }

    fn validate(&mut self, _epoch: usize, _bar: &ProgressBar) -> Result<Evaluation> {
        validate(
            &self.trainer,
            self.val,
            &self.val_ids,
            &self.classes,
            self.config,
        )
    }

    fn check(&self, epoch: usize, trained: &SegTrained, val: &Evaluation) -> Result<()> {
        let (train_ce, val_ce) = (trained.stats.mean_loss(), val.mean_ce());
        if train_ce.is_finite() && val_ce.is_finite() {
            return Ok(());
        }
        Err(TrainError::Invalid(format!(
            "segmentation epoch {epoch}: the cross-entropy is not finite (training {train_ce}, \
             validation {val_ce}); the run diverged, try a lower learning_rate"
        )))
    }

    fn improved(&mut self, _epoch: usize, val: &Evaluation) -> bool {
        self.record.best_val_ce.is_none_or(|b| val.mean_ce() < b)
    }

    fn metrics(
        &self,
        epoch: usize,
        trained: &SegTrained,
        val: &Evaluation,
        best: bool,
        timing: EpochTiming,
    ) -> SegEpochMetrics {
        let c = &val.confusion;
        SegEpochMetrics {
            epoch,
            train_ce: trained.stats.mean_loss(),
            train_pixel_accuracy: trained.stats.accuracy(),
            val_ce: val.mean_ce(),
            val_pixel_accuracy: c.overall_accuracy(),
            val_mean_iou: c.mean_iou(),
            val_mean_object_iou: c.mean_object_iou(),
            val_iou: c.per_class_iou(),
            images: trained.images,
            seconds: timing.seconds,
            images_per_s: trained.images as f64 / timing.train_seconds,
            learning_rate: trained.learning_rate,
            best,
        }
    }

    fn export(&self, dir: &Path, metrics: &SegEpochMetrics) -> Result<()> {
        let config = self.config;
        let export = SegExport {
            format: SEG_EXPORT_FORMAT.into(),
            // The network resizes frames as its training did.
            segnet: config.segnet.clone().with_input_scale(config.image_scale),
            objects: self.record.objects.clone(),
            epoch: metrics.epoch,
            val_ce: metrics.val_ce,
            val_mean_iou: metrics.val_mean_iou,
            image_scale: config.image_scale,
            seed: config.seed,
            written_by: format!("pam-train {}", env!("CARGO_PKG_VERSION")),
        };
        write_export(dir, self.trainer.model(), &export)
    }

    fn record(&mut self, epoch: usize, metrics: &SegEpochMetrics, best: bool) {
        tracing::info!(
            epoch,
            train_ce = metrics.train_ce,
            val_ce = metrics.val_ce,
            val_mean_iou = ?metrics.val_mean_iou,
            best,
            "segmentation epoch done"
        );
        if best {
            self.record.best_epoch = Some(epoch);
            self.record.best_val_ce = Some(metrics.val_ce);
        }
        self.record.history.push(metrics.clone());
    }

    fn state(&self) -> SegRecord {
        self.record.clone()
    }

    fn save(&self, dir: &Path) -> Result<()> {
        self.trainer.save(dir)
    }
}

/// The validation scores of the trainer's network on the frames `ids` of `val`, read
/// `batch_size` at a time (the whole subset need not fit in memory).
fn validate(
    trainer: &SegTrainer,
    val: &SegFrames,
    ids: &[usize],
    classes: &ClassMap,
    config: &SegTrainingConfig,
) -> Result<Evaluation> {
    let model = trainer.model().valid();
    let device = trainer.device().clone().without_autodiff();
    let mut total = Evaluation {
        ce_sum: 0.0,
        confusion: Confusion::new(config.segnet.num_classes),
    };
    for chunk in ids.chunks(config.batch_size) {
        let samples = chunk
            .par_iter()
            .map(|&i| frame_sample(&val.frame(i)?, classes, config.image_scale))
            .collect::<Result<Vec<_>>>()?;
        let e = evaluate(&model, &samples, config.batch_size, &device);
        total.ce_sum += e.ce_sum;
        total.confusion.merge(&e.confusion);
    }
    Ok(total)
}
