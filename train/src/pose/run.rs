//! A whole pose training run: the [`Task`] the learner runs, epochs of training samples in
//! whichever phase the schedule is in (the estimator, then the refiner), validation, the
//! schedule's decay and phase change, `best/` and `last/`, and the summary.

use std::path::Path;
use std::time::Instant;

use indicatif::ProgressBar;
use pam_infer::weights::Weights;
use pam_infer::weights::card::{CardObject, ModelCard, Provenance};
use serde::{Deserialize, Serialize};

use super::config::PoseTrainingConfig;
use super::trainer::{PoseTrainer, SampleStats};
use crate::data::{Loader, ObjectTable, PoseSample, SizeBatcher};
use crate::error::Result;
use crate::learner::{BEST_DIR, EpochTiming, Task, fit, resume_point};
use crate::run_dir::RunDir;
use crate::schedule::{Phase, Schedule, Transition};

/// What a checkpoint records besides the epoch and the tensors.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct PoseRecord {
    schedule: Schedule,
    /// Training samples seen so far.
    samples_seen: u64,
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
    let mut first = 1;
    let mut samples_seen = 0u64;
    if resume && let Some((epoch, dir, record)) = resume_point::<PoseRecord>(&run)? {
        trainer.load(&dir, record.schedule)?;
        samples_seen = record.samples_seen;
        first = epoch + 1;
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
    let epochs = config.epochs;
    let mut task = PoseTask {
        config,
        data,
        trainer,
        diameters_m,
        samples_seen,
        transition: Transition::default(),
    };
    let epochs = fit(&mut task, &run, first, epochs, progress)?;
    let best = read_best(&run)?;
    Ok(PoseRunSummary {
        epochs,
        best_distance_m: best.as_ref().map(|m| m.val_distance_m),
        best_pass_rate: best.map(|m| m.val_pass_rate),
        weights_dir: run.weights_dir(BEST_DIR),
    })
}

/// Pose training as a learner task.
struct PoseTask<'a> {
    config: PoseTrainingConfig,
    data: &'a PoseRunData<'a>,
    trainer: PoseTrainer,
    /// Object diameters (metres) by class, for the pass rate.
    diameters_m: Vec<f64>,
    samples_seen: u64,
    /// What the last validation changed in the schedule.
    transition: Transition,
}

/// An epoch's training figures.
struct PoseTrained {
    /// The network the epoch trained (and validates with).
    phase: Phase,
    totals: EpochTotals,
    skipped: usize,
}

/// Mean validation distance (metres), the fraction under 0.1 x diameter, and the count.
struct PoseValidated {
    distance_m: f64,
    pass_rate: f64,
    samples: usize,
}

impl PoseTask<'_> {
    /// Training samples in `epoch` (every epoch has the same count).
    fn samples_per_epoch(&self) -> usize {
        let per_epoch = self.data.train.len() * self.config.repeat_epoch;
        self.config
            .max_samples_per_epoch
            .map_or(per_epoch, |m| m.min(per_epoch))
    }
}

impl Task for PoseTask<'_> {
    type State = PoseRecord;
    type Trained = PoseTrained;
    type Validated = PoseValidated;
    type Metrics = EpochMetrics;

    fn label(&self, epoch: usize) -> String {
        format!("epoch {epoch}")
    }

    fn epoch_len(&self, _epoch: usize) -> u64 {
        self.samples_per_epoch() as u64
    }

    fn train_epoch(&mut self, epoch: usize, pb: &ProgressBar) -> Result<PoseTrained> {
        let t0 = Instant::now();
        let n = self.samples_per_epoch();
        let config = &self.config;
        let trainer = &mut self.trainer;
        trainer.seed_epoch(epoch);
        // The phase this epoch trains and validates in; `observe` may move to the next.
        let phase = trainer.schedule().phase;
        let mut totals = EpochTotals::default();
        let mut skipped = 0usize;
        let mut taken = 0usize;
        let mut batcher = SizeBatcher::new(config.batch_size);
        // Full batches wait here until every device has one.
        let mut queue: Vec<Vec<PoseSample>> = Vec::new();
        // An epoch is `repeat_epoch` passes, each its own seeded shuffle (LineMod: 20).
        'passes: for pass in 0..config.repeat_epoch {
            let pass_id = ((epoch - 1) * config.repeat_epoch + pass) as u64;
            let mut items = self.data.train.epoch(pass_id);
            for item in items.by_ref() {
                if taken >= n {
                    break 'passes;
                }
                let loaded = item?;
                taken += 1;
                if let Some(batch) = batcher.push(loaded.sample) {
                    queue.push(batch);
                    if queue.len() == trainer.device_count() {
                        train_queued(trainer, &mut queue, &mut totals, pb, t0);
                    }
                }
            }
            skipped += items.skipped();
        }
        // The partial batches of the epoch's last samples, so every epoch trains on all it took.
        queue.extend(batcher.drain());
        train_queued(trainer, &mut queue, &mut totals, pb, t0);
        trainer.step();
        self.samples_seen += totals.samples as u64;
        Ok(PoseTrained {
            phase,
            totals,
            skipped,
        })
    }

    fn validate(&mut self, _epoch: usize, pb: &ProgressBar) -> Result<PoseValidated> {
        let val = self.data.val;
        let n = self
            .config
            .max_val_samples
            .map_or(val.len(), |m| m.min(val.len()));
        pb.set_length(n as u64);
        pb.set_position(0);
        let (mut sum, mut pass, mut count) = (0.0, 0usize, 0usize);
        // Epoch 0 of the validation loader every time: the same samples after every epoch.
        for item in val.epoch(0).take(n) {
            pb.inc(1);
            let sample = item?.sample;
            let d = self.trainer.validate_sample(&sample);
            sum += d;
            count += 1;
            if d < 0.1 * self.diameters_m[sample.class] {
                pass += 1;
            }
        }
        if count == 0 {
            return Ok(PoseValidated {
                distance_m: f64::NAN,
                pass_rate: 0.0,
                samples: 0,
            });
        }
        Ok(PoseValidated {
            distance_m: sum / count as f64,
            pass_rate: pass as f64 / count as f64,
            samples: count,
        })
    }

    fn improved(&mut self, epoch: usize, val: &PoseValidated) -> bool {
        self.transition = self.trainer.observe(val.distance_m, epoch);
        self.transition.improved
    }

    fn metrics(
        &self,
        epoch: usize,
        trained: &PoseTrained,
        val: &PoseValidated,
        best: bool,
        timing: EpochTiming,
    ) -> EpochMetrics {
        let schedule = self.trainer.schedule();
        let t = &trained.totals;
        let done = t.samples;
        EpochMetrics {
            epoch,
            phase: trained.phase,
            train_loss: t.loss / done.max(1) as f64,
            train_distance_m: t.distance_m / done.max(1) as f64,
            val_distance_m: val.distance_m,
            val_pass_rate: val.pass_rate,
            val_samples: val.samples,
            learning_rate: schedule.learning_rate,
            w: schedule.w,
            samples: done,
            skipped: trained.skipped,
            samples_per_second: done as f64 / timing.train_seconds,
            seconds: timing.seconds,
            best,
        }
    }

    fn export(&self, dir: &Path, metrics: &EpochMetrics) -> Result<()> {
        export(&self.trainer, self.data, metrics, dir)
    }

    fn exported_every_epoch(&self) -> &'static [&'static str] {
        &["last"]
    }

    fn record(&mut self, epoch: usize, metrics: &EpochMetrics, _best: bool) {
        let schedule = self.trainer.schedule();
        if self.transition.decayed {
            tracing::info!(
                "epoch {epoch}: lr and w decayed to {:.3e} and {:.4}",
                schedule.learning_rate,
                schedule.w
            );
        }
        if self.transition.started_refining {
            tracing::info!("epoch {epoch}: the refiner starts training");
        }
        tracing::info!(
            "epoch {epoch}: train loss {:.4}, val distance {:.1} mm, {:.1}% under 0.1 d",
            metrics.train_loss,
            metrics.val_distance_m * 1000.0,
            metrics.val_pass_rate * 100.0
        );
    }

    fn state(&self) -> PoseRecord {
        PoseRecord {
            schedule: self.trainer.schedule().clone(),
            samples_seen: self.samples_seen,
        }
    }

    fn save(&self, dir: &Path) -> Result<()> {
        self.trainer.save(dir)
    }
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
