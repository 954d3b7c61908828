//! A whole pose training run: epochs of training samples, validation, the schedule, metrics,
//! checkpoints, the exported weights and the summary.

use std::path::Path;
use std::time::Instant;

use crate::progress::bar;
use pam_infer::weights::Weights;
use pam_infer::weights::card::{CardObject, ModelCard, Provenance};
use serde::{Deserialize, Serialize};

use super::config::PoseTrainingConfig;
use super::trainer::{PoseTrainer, SampleStats};
use crate::data::{Loader, ObjectTable, PoseSample, SizeBatcher};
use crate::error::Result;
use crate::run_dir::RunDir;
use crate::schedule::{Phase, Schedule};

/// What a checkpoint records besides the tensors.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CheckpointState {
    /// The last completed epoch.
    pub epoch: usize,
    pub schedule: Schedule,
    /// Training samples seen so far.
    pub samples_seen: u64,
}

/// One epoch's line in `metrics.jsonl`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpochMetrics {
    pub epoch: usize,
    /// The network this epoch trained (and validated with).
    pub phase: Phase,
    pub train_loss: f64,
    /// Mean distance of the most confident hypothesis on the training samples, metres.
    pub train_distance_m: f64,
    /// Mean validation distance (ADD, or ADD-S for symmetric objects), metres.
    pub val_distance_m: f64,
    /// Validation samples under 0.1 x the object's diameter (LineMod's criterion).
    pub val_pass_rate: f64,
    pub val_samples: usize,
    pub learning_rate: f64,
    pub w: f64,
    pub samples: usize,
    pub skipped: usize,
    pub samples_per_second: f64,
    pub seconds: f64,
    pub best: bool,
}

/// The end of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PoseRunSummary {
    pub epochs: Vec<EpochMetrics>,
    pub best_distance_m: Option<f64>,
    pub best_pass_rate: Option<f64>,
    pub weights_dir: std::path::PathBuf,
}

impl PoseRunSummary {
    /// A plain table, one row per epoch of this process.
    pub fn table(&self) -> String {
        let mut s = String::from(
            "epoch  phase      train loss  train dist (mm)  val dist (mm)  val < 0.1d  samples/s\n",
        );
        for e in &self.epochs {
            s.push_str(&format!(
                "{:>5}  {:<9}  {:>10.4}  {:>15.1}  {:>13.1}  {:>9.1}%  {:>9.2}{}\n",
                e.epoch,
                format!("{:?}", e.phase).to_lowercase(),
                e.train_loss,
                e.train_distance_m * 1000.0,
                e.val_distance_m * 1000.0,
                e.val_pass_rate * 100.0,
                e.samples_per_second,
                if e.best { "  *" } else { "" }
            ));
        }
        s
    }
}

/// An epoch's running sums, and the progress bar's message.
#[derive(Debug, Default)]
struct EpochTotals {
    loss: f64,
    distance_m: f64,
    samples: usize,
}

impl EpochTotals {
    fn add(&mut self, stats: &[SampleStats], pb: &indicatif::ProgressBar, t0: Instant) {
        let before = self.samples;
        for s in stats {
            self.loss += s.loss;
            self.distance_m += s.distance_m;
        }
        self.samples += stats.len();
        pb.inc(stats.len() as u64);
        if self.samples / 8 > before / 8 {
            pb.set_message(format!(
                "loss {:.4}  dist {:.1} mm  {:.1} samples/s",
                self.loss / self.samples as f64,
                self.distance_m / self.samples as f64 * 1000.0,
                self.samples as f64 / t0.elapsed().as_secs_f64()
            ));
        }
    }
}

/// Trains the queued batches, one per device at a time, and empties the queue.
fn train_queued(
    trainer: &mut PoseTrainer,
    queue: &mut Vec<Vec<PoseSample>>,
    totals: &mut EpochTotals,
    pb: &indicatif::ProgressBar,
    t0: Instant,
) {
    if queue.is_empty() {
        return;
    }
    let batches: Vec<&[PoseSample]> = queue.iter().map(Vec::as_slice).collect();
    totals.add(&trainer.train_batches(&batches), pb, t0);
    queue.clear();
}

/// The inputs of a run besides its config.
pub struct PoseRunData<'a> {
    pub train: &'a Loader,
    pub val: &'a Loader,
    pub objects: &'a ObjectTable,
    /// Object names and diameters (mm) by obj_id, for the card and the pass rate.
    pub catalogue: &'a scenes::Catalogue,
    /// The dataset folders, recorded in the card's provenance.
    pub inputs: Vec<String>,
}

/// Trains from `config` into `out`, or continues the run there when `resume` (with the run's
/// saved config, except `epochs`, taken from `config`), data-parallel on `devices` when there
/// are several ([`PoseTrainer::on_devices`]).
pub fn run_pose_training(
    config: PoseTrainingConfig,
    data: &PoseRunData<'_>,
    out: &Path,
    resume: bool,
    devices: Vec<burn::prelude::Device>,
    progress: bool,
) -> Result<PoseRunSummary> {
    // A config the trainer would refuse leaves no run folder behind.
    config.check()?;
    let (run, config) = if resume {
        // The saved config rules; only the number of epochs may grow.
        let (run, mut saved): (RunDir, PoseTrainingConfig) =
            RunDir::open_upgraded(out, PoseTrainingConfig::upgrade_json)?;
        saved.epochs = config.epochs;
        (run, saved)
    } else {
        (RunDir::create(out, &config)?, config)
    };
    let mut trainer = PoseTrainer::on_devices(config.clone(), devices)?;
    let mut start = 1;
    let mut samples_seen = 0u64;
    if resume && let Some((epoch, dir, state)) = run.latest_checkpoint::<CheckpointState>()? {
        trainer.load(&dir, state.schedule)?;
        run.truncate_metrics_after(epoch)?;
        samples_seen = state.samples_seen;
        start = epoch + 1;
        tracing::info!("resuming {} after epoch {epoch}", out.display());
    }
    let diameters_m: Vec<f64> = data
        .objects
        .entries()
        .iter()
        .map(|e| {
            data.catalogue
                .get(e.obj_id)
                .map_or(f64::NAN, |m| m.info.diameter_mm / 1000.0)
        })
        .collect();

    let mut epochs = Vec::new();
    for epoch in start..=config.epochs {
        let t0 = Instant::now();
        trainer.seed_epoch(epoch);
        // The phase this epoch trains and validates in; `observe` may move to the next.
        let phase = trainer.schedule().phase;
        let per_epoch = data.train.len() * config.repeat_epoch;
        let n = config
            .max_samples_per_epoch
            .map_or(per_epoch, |m| m.min(per_epoch));
        let pb = bar(n as u64, progress, &format!("epoch {epoch}"));
        let mut totals = EpochTotals::default();
        let mut skipped = 0usize;
        let mut taken = 0usize;
        let mut batcher = SizeBatcher::new(config.batch_size);
        // Full batches wait here until every device has one.
        let mut queue: Vec<Vec<PoseSample>> = Vec::new();
        // An epoch is `repeat_epoch` passes, each its own seeded shuffle (LineMod: 20).
        'passes: for pass in 0..config.repeat_epoch {
            let pass_id = ((epoch - 1) * config.repeat_epoch + pass) as u64;
            let mut items = data.train.epoch(pass_id);
            for item in items.by_ref() {
                if taken >= n {
                    break 'passes;
                }
                let loaded = item?;
                taken += 1;
                if let Some(batch) = batcher.push(loaded.sample) {
                    queue.push(batch);
                    if queue.len() == trainer.device_count() {
                        train_queued(&mut trainer, &mut queue, &mut totals, &pb, t0);
                    }
                }
            }
            skipped += items.skipped();
        }
        // The partial batches of the epoch's last samples, so every epoch trains on all it took.
        queue.extend(batcher.drain());
        train_queued(&mut trainer, &mut queue, &mut totals, &pb, t0);
        let (loss_sum, dist_sum, done) = (totals.loss, totals.distance_m, totals.samples);
        trainer.step();
        pb.finish_and_clear();
        let train_seconds = t0.elapsed().as_secs_f64();
        samples_seen += done as u64;

        let (val_distance_m, val_pass_rate, val_samples) = validate(
            &trainer,
            data.val,
            &diameters_m,
            config.max_val_samples,
            progress,
        )?;
        let transition = trainer.observe(val_distance_m, epoch);
        let schedule = trainer.schedule().clone();
        let metrics = EpochMetrics {
            epoch,
            phase,
            train_loss: loss_sum / done.max(1) as f64,
            train_distance_m: dist_sum / done.max(1) as f64,
            val_distance_m,
            val_pass_rate,
            val_samples,
            learning_rate: schedule.learning_rate,
            w: schedule.w,
            samples: done,
            skipped,
            samples_per_second: done as f64 / train_seconds,
            seconds: t0.elapsed().as_secs_f64(),
            best: transition.improved,
        };
        if transition.decayed {
            tracing::info!(
                "epoch {epoch}: lr and w decayed to {:.3e} and {:.4}",
                schedule.learning_rate,
                schedule.w
            );
        }
        if transition.started_refining {
            tracing::info!("epoch {epoch}: the refiner starts training");
        }
        tracing::info!(
            "epoch {epoch}: train loss {:.4}, val distance {:.1} mm, {:.1}% under 0.1 d",
            metrics.train_loss,
            val_distance_m * 1000.0,
            val_pass_rate * 100.0
        );
        let write_weights = |dir: &Path| -> Result<()> {
            export(&trainer, data, &metrics, dir)?;
            Ok(())
        };
        if transition.improved {
            run.replace_weights("best", write_weights)?;
        }
        run.replace_weights("last", write_weights)?;
        run.log_metrics(&metrics)?;
        let state = CheckpointState {
            epoch,
            schedule,
            samples_seen,
        };
        run.write_checkpoint(epoch, &state, |dir| trainer.save(dir))?;
        epochs.push(metrics);
    }
    let best = read_best(&run)?;
    Ok(PoseRunSummary {
        epochs,
        best_distance_m: best.as_ref().map(|m| m.val_distance_m),
        best_pass_rate: best.map(|m| m.val_pass_rate),
        weights_dir: run.weights_dir("best"),
    })
}

/// The best epoch of the whole run (including epochs of earlier processes).
fn read_best(run: &RunDir) -> Result<Option<EpochMetrics>> {
    let path = run.root().join(crate::run_dir::METRICS_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let text = scenes::io::read_text(&path)?;
    Ok(text
        .lines()
        .rev()
        .filter_map(|l| serde_json::from_str::<EpochMetrics>(l).ok())
        .find(|m| m.best))
}

/// Mean validation distance (metres), the fraction under 0.1 x diameter, and the count.
fn validate(
    trainer: &PoseTrainer,
    val: &Loader,
    diameters_m: &[f64],
    max: Option<usize>,
    progress: bool,
) -> Result<(f64, f64, usize)> {
    let n = max.map_or(val.len(), |m| m.min(val.len()));
    let pb = bar(n as u64, progress, "validation");
    let (mut sum, mut pass, mut count) = (0.0, 0usize, 0usize);
    // Epoch 0 of the validation loader every time: the same samples after every epoch.
    for item in val.epoch(0).take(n) {
        pb.inc(1);
        let sample = item?.sample;
        let d = trainer.validate_sample(&sample);
        sum += d;
        count += 1;
        if d < 0.1 * diameters_m[sample.class] {
            pass += 1;
        }
    }
    pb.finish_and_clear();
    if count == 0 {
        return Ok((f64::NAN, 0.0, 0));
    }
    Ok((sum / count as f64, pass as f64 / count as f64, count))
}

/// Writes a pam-infer weights folder of the trainer's current networks.
fn export(
    trainer: &PoseTrainer,
    data: &PoseRunData<'_>,
    metrics: &EpochMetrics,
    dir: &Path,
) -> Result<()> {
    let config = trainer.config();
    let objects: Vec<CardObject> = data
        .objects
        .entries()
        .iter()
        .map(|e| CardObject {
            class_index: e.class,
            obj_id: e.obj_id,
            name: data
                .catalogue
                .get(e.obj_id)
                .map_or_else(|| format!("obj_{:06}", e.obj_id), |m| m.name.clone()),
            symmetric: e.symmetric,
        })
        .collect();
    let mut training = serde_json::Map::new();
    training.insert("preset".into(), config.preset.clone().into());
    training.insert("seed".into(), config.seed.into());
    training.insert("epoch".into(), metrics.epoch.into());
    training.insert("val_distance_m".into(), metrics.val_distance_m.into());
    training.insert("val_pass_rate".into(), metrics.val_pass_rate.into());
    let refined = trainer.schedule().phase == Phase::Refiner;
    let mut card = ModelCard::new(
        config.estimator.clone(),
        refined.then(|| config.refiner.clone()),
        objects,
        Provenance {
            source: "pam-train".into(),
            inputs: data.inputs.clone(),
            training,
            written_by: format!("pam-train {}", env!("CARGO_PKG_VERSION")),
        },
    );
    card.refine_iterations = if refined { config.refine_iterations } else { 0 };
    let weights = Weights {
        card,
        estimator: trainer.estimator(),
        refiner: refined.then(|| trainer.refiner()),
        segmentation: None,
    };
    weights.save(dir)?;
    Ok(())
}
