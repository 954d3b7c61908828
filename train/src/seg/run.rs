//! A segmentation training run from start to end: epochs over a seeded shuffle, validation
//! after each, metrics lines, a checkpoint per epoch, the best network (lowest validation
//! cross-entropy, as DenseFusion keeps it) exported to `best/`, and `--resume`.
//!
//! Resuming continues exactly: epoch `e` depends only on the checkpoint of epoch `e - 1` and
//! on streams seeded by `(seed, e)` (the frame order, each sample's augmentation, burn's own
//! generator), so N epochs in one go and N - 1 then a resume give the same network.

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use burn::prelude::*;

use super::config::SegTrainingConfig;
use super::data::{
    SegFrames, SegSample, Stream, augment, epoch_order, frame_sample, stream_rng, stream_seed,
    validation_subset,
};
use super::labels::ClassMap;
use super::summary::{SegEpochMetrics, SegRunSummary};
use super::trainer::{SegTrainer, evaluate};
use super::weights_folder::{SEG_EXPORT_FORMAT, SegExport, write_export};
use crate::error::{Result, TrainError};
use crate::run_dir::{CONFIG_FILE, RunDir};
use crate::scores::{Confusion, Evaluation, StepStats};

/// The run folder's `best/`.
pub const BEST_DIR: &str = "best";

/// `state.json` of a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SegRunState {
    /// The last epoch done.
    epoch: usize,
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
    let config_path = out.join(CONFIG_FILE);
    config.validate(&config_path, classes.len())?;
    let (run, config, resumed) = if resume {
        let (run, saved): (RunDir, SegTrainingConfig) = RunDir::open(out)?;
        crate::run_dir::check_resume_config(&saved, config, &config_path)?;
        if saved.epochs != config.epochs {
            let json = serde_json::to_vec_pretty(config).expect("configs serialise");
            scenes::io::write_atomic(&config_path, &json)?;
        }
        let resumed = match run.latest_checkpoint::<SegRunState>()? {
            Some((epoch, dir, state)) => {
                if state.objects != objects {
                    return Err(TrainError::Config {
                        file: dir.join(crate::run_dir::STATE_FILE),
                        field: "objects".into(),
                        message: format!(
                            "the run trains objects {:?}; asked to resume it for {objects:?}",
                            state.objects
                        ),
                    });
                }
                run.truncate_metrics_after(epoch)?;
                Some((SegTrainer::load(config, &dir, device)?, state))
            }
            None => None,
        };
        (run, config.clone(), resumed)
    } else {
        (RunDir::create(out, config)?, config.clone(), None)
    };
    let (mut trainer, mut state) = match resumed {
        Some(r) => r,
        None => {
            let init = stream_seed(config.seed, Stream::Device, 0, 0);
            let state = SegRunState {
                epoch: 0,
                objects: objects.to_vec(),
                best_epoch: None,
                best_val_ce: None,
                history: Vec::new(),
            };
            (SegTrainer::new(&config, init, device), state)
        }
    };

    let val_ids = validation_subset(val.len(), config.val_samples, config.seed);
    for epoch in state.epoch + 1..=config.epochs {
        let started = Instant::now();
        trainer
            .device()
            .seed(stream_seed(config.seed, Stream::Device, epoch as u64, 0));
        let order = epoch_order(train.len(), config.samples_per_epoch, config.seed, epoch);
        let bar = progress_bar(order.len(), epoch, config.epochs);
        let mut stats = StepStats::default();
        for (b, chunk) in order.chunks(config.batch_size).enumerate() {
            let first = b * config.batch_size;
            let samples = chunk
                .par_iter()
                .enumerate()
                .map(|(j, &i)| {
                    let mut sample = frame_sample(&train.frame(i)?, &classes, config.image_scale)?;
                    let pos = (first + j) as u64;
                    let mut rng = stream_rng(config.seed, Stream::Augment, epoch as u64, pos);
                    augment(&mut sample, &config.augment, &mut rng);
                    Ok(sample)
                })
                .collect::<Result<Vec<SegSample>>>()?;
            stats.add(trainer.step(&samples));
            bar.inc(chunk.len() as u64);
            let rate = (first + chunk.len()) as f64 / started.elapsed().as_secs_f64();
            bar.set_message(format!(
                "CE {:.4}  acc {:.3}  {rate:.2} img/s",
                stats.mean_loss(),
                stats.accuracy()
            ));
        }
        let train_seconds = started.elapsed().as_secs_f64();
        bar.set_message("validating");
        let eval = validate(&trainer, val, &val_ids, &classes, &config)?;
        bar.finish_and_clear();

        let val_ce = eval.mean_ce();
        // A diverged epoch is not checkpointed (the state could not even be written as
        // JSON); the previous checkpoint stays the one to resume from.
        if !(stats.mean_loss().is_finite() && val_ce.is_finite()) {
            return Err(TrainError::Invalid(format!(
                "segmentation epoch {epoch}: the cross-entropy is not finite (training {}, \
                 validation {val_ce}); the run diverged, try a lower learning_rate",
                stats.mean_loss()
            )));
        }
        let best = state.best_val_ce.is_none_or(|b| val_ce < b);
        let c = &eval.confusion;
        let metrics = SegEpochMetrics {
            epoch,
            train_ce: stats.mean_loss(),
            train_pixel_accuracy: stats.accuracy(),
            val_ce,
            val_pixel_accuracy: c.overall_accuracy(),
            val_mean_iou: c.mean_iou(),
            val_mean_object_iou: c.mean_object_iou(),
            val_iou: c.per_class_iou(),
            images: order.len(),
            seconds: started.elapsed().as_secs_f64(),
            images_per_s: order.len() as f64 / train_seconds,
            learning_rate: config.learning_rate,
            best,
        };
        tracing::info!(
            epoch,
            train_ce = metrics.train_ce,
            val_ce,
            val_mean_iou = ?metrics.val_mean_iou,
            best,
            "segmentation epoch done"
        );
        run.log_metrics(&metrics)?;
        // The best network goes out before the checkpoint that records it, so a run killed
        // in between redoes the epoch (identically) and exports again.
        if best {
            let export = SegExport {
                format: SEG_EXPORT_FORMAT.into(),
                segnet: config.segnet.clone(),
                objects: objects.to_vec(),
                epoch,
                val_ce,
                val_mean_iou: metrics.val_mean_iou,
                image_scale: config.image_scale,
                seed: config.seed,
                written_by: format!("pam-train {}", env!("CARGO_PKG_VERSION")),
            };
            run.replace_weights(BEST_DIR, |dir| write_export(dir, trainer.model(), &export))?;
            state.best_epoch = Some(epoch);
            state.best_val_ce = Some(val_ce);
        }
        state.epoch = epoch;
        state.history.push(metrics);
        run.write_checkpoint(epoch, &state, |dir| trainer.save(dir))?;
    }

    let summary = SegRunSummary {
        epochs: state.history,
        best_epoch: state.best_epoch,
        best_dir: state
            .best_epoch
            .map(|_| run.weights_dir(BEST_DIR))
            .unwrap_or_else(PathBuf::new),
        objects: objects.to_vec(),
    };
    eprintln!("{summary}");
    Ok(summary)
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

fn progress_bar(len: usize, epoch: usize, epochs: usize) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} {msg} [{elapsed_precise}<{eta_precise}]",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("seg epoch {epoch}/{epochs}"));
    bar
}
