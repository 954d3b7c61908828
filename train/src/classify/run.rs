//! A classification training run: the [`Task`] the learner runs, epochs over a seeded shuffle,
//! the test split scored after each, the network with the highest test overall accuracy
//! exported to `best/`, and `--resume`.
//!
//! ModelNet40 has no validation split, and PointNet's and DGCNN's scripts report the best
//! test epoch; `best/` follows them, so its accuracy is an optimistic (test-selected) number,
//! and the last epoch's is the unselected one.
//!
//! Resuming continues exactly: epoch `e` depends only on the checkpoint of epoch `e - 1` and on
//! streams seeded by (seed, e, batch), so N epochs in one go and N - 1 then a resume give the
//! same network, bit for bit.

use std::path::Path;

use burn::prelude::*;
use indicatif::ProgressBar;
use pam_infer::model::classify::ClassifierConfig;
use serde::{Deserialize, Serialize};

use super::config::ClassifyTrainingConfig;
use super::data::{
    AugmentAt, ClassSamples, DEVICE_TAG, INIT_TAG, epoch_order, load_batch, train_batches,
};
use super::summary::{ClassifyEpochMetrics, ClassifyRunSummary};
use super::trainer::{CLASSIFIER_FILE, ClassifyTrainer};
use crate::data::seeds::derive_seed;
use crate::error::{Result, TrainError};
use crate::learner::{EpochTiming, Task, check_recorded, fit, open_run};
use crate::run_dir::CONFIG_FILE;
use crate::scores::{Evaluation, StepStats};

pub use crate::learner::BEST_DIR;
/// The card of an exported classifier (`best/classifier.json`).
pub const CLASSIFIER_CARD_FILE: &str = "classifier.json";
/// The card's `format`.
pub const CLASSIFIER_EXPORT_FORMAT: &str = "pam-classifier/1";

/// What a checkpoint records besides the epoch and the tensors.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct ClassifyRecord {
    class_names: Vec<String>,
    best_epoch: Option<usize>,
    best_accuracy: Option<f64>,
    history: Vec<ClassifyEpochMetrics>,
}

/// `best/classifier.json`: what the exported network is and how good.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassifierCard {
    pub format: String,
    pub classifier: ClassifierConfig,
    pub class_names: Vec<String>,
    /// Points per cloud it was trained on.
    pub points: usize,
    pub epoch: usize,
    pub test_overall_accuracy: f64,
    pub test_class_mean_accuracy: f64,
    pub seed: u64,
    pub written_by: String,
}

/// Trains `config`'s classifier on `train`, scoring `test` after every epoch, into the run
/// folder `out`. With `resume`, continues the run in `out` from its newest checkpoint (the
/// config must be the one it was started with, except `epochs`, which may grow). Runs on
/// `device` (its autodiff twin). A progress bar shows on a terminal.
pub fn run_classify_training(
    config: &ClassifyTrainingConfig,
    train: &dyn ClassSamples,
    test: &dyn ClassSamples,
    out: &Path,
    resume: bool,
    device: &Device,
) -> Result<ClassifyRunSummary> {
    if train.class_names() != test.class_names() {
        return Err(TrainError::Invalid(format!(
            "the training split's classes {:?} differ from the test split's {:?}",
            train.class_names(),
            test.class_names()
        )));
    }
    if train.len() < config.batch_size {
        return Err(TrainError::Invalid(format!(
            "{} training clouds: fewer than one batch of {} (the last partial batch is dropped)",
            train.len(),
            config.batch_size
        )));
    }
    if test.is_empty() {
        return Err(TrainError::Invalid("the test split has no clouds".into()));
    }
    config.validate(&out.join(CONFIG_FILE), train.class_count())?;
    let class_names = train.class_names().to_vec();

    let (run, resumed) = open_run::<_, ClassifyRecord>(out, config, resume, |_| {})?;
    let (first, trainer, record) = match resumed {
        Some((epoch, dir, record)) => {
            check_recorded(&dir, "class_names", &record.class_names, &class_names)?;
            (
                epoch + 1,
                ClassifyTrainer::load(config, &dir, device)?,
                record,
            )
        }
        None => {
            let record = ClassifyRecord {
                class_names: class_names.clone(),
                best_epoch: None,
                best_accuracy: None,
                history: Vec::new(),
            };
            let init = derive_seed(config.seed, &[INIT_TAG]);
            (1, ClassifyTrainer::new(config, init, device), record)
        }
    };
    let mut task = ClassifyTask {
        config,
        train,
        test,
        trainer,
        record,
    };
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    fit(&mut task, &run, first, config.epochs, progress)?;

    let record = task.record;
    let summary = ClassifyRunSummary {
        epochs: record.history,
        best_epoch: record.best_epoch,
        best_dir: record
            .best_epoch
            .map(|_| run.weights_dir(BEST_DIR))
            .unwrap_or_default(),
        class_names,
    };
    eprintln!("{summary}");
    Ok(summary)
}

/// Classification as a learner task.
struct ClassifyTask<'a> {
    config: &'a ClassifyTrainingConfig,
    train: &'a dyn ClassSamples,
    test: &'a dyn ClassSamples,
    trainer: ClassifyTrainer,
    record: ClassifyRecord,
}

/// The test split's overall and class-mean accuracy, with the rest of its evaluation.
struct Tested {
    eval: Evaluation,
    overall: f64,
    class_mean: f64,
}

impl Task for ClassifyTask<'_> {
    type State = ClassifyRecord;
    type Trained = StepStats;
    type Validated = Tested;
    type Metrics = ClassifyEpochMetrics;

    fn label(&self, epoch: usize) -> String {
        format!("classify epoch {epoch}/{}", self.config.epochs)
    }

    fn epoch_len(&self, _epoch: usize) -> u64 {
        (self.train.len() / self.config.batch_size) as u64
    }

    fn train_epoch(&mut self, epoch: usize, bar: &ProgressBar) -> Result<StepStats> {
        let config = self.config;
        let started = std::time::Instant::now();
        let lr = config.learning_rate(epoch);
        let order = epoch_order(self.train.len(), config.seed, epoch);
        let mut stats = StepStats::default();
        for (b, ids) in train_batches(&order, config.batch_size).enumerate() {
            let augment = AugmentAt {
                config: &config.augment,
                seed: config.seed,
                epoch,
                batch: b,
            };
            let batch = load_batch(self.train, ids, config.points, Some(augment))?;
            // Dropout draws from burn's generator: reseeded per batch, it draws the same
            // masks after a resume and whatever ran before.
            self.trainer.device().seed(derive_seed(
                config.seed,
                &[DEVICE_TAG, epoch as u64, b as u64],
            ));
            stats.add(self.trainer.step(&batch, lr));
            bar.inc(1);
            let rate = stats.samples as f64 / started.elapsed().as_secs_f64();
            bar.set_message(format!(
                "loss {:.4}  acc {:.3}  {rate:.1} clouds/s",
                stats.mean_loss(),
                stats.accuracy()
            ));
        }
        Ok(stats)
    }

    fn validate(&mut self, _epoch: usize, _bar: &ProgressBar) -> Result<Tested> {
        let eval = self.trainer.evaluate(self.test)?;
        let c = &eval.confusion;
        let overall = c.overall_accuracy().expect("the test split has clouds");
        let class_mean = c.class_mean_accuracy().expect("the test split has clouds");
        Ok(Tested {
            eval,
            overall,
            class_mean,
        })
    }

    fn check(&self, epoch: usize, trained: &StepStats, tested: &Tested) -> Result<()> {
        let (loss, test_ce) = (trained.mean_loss(), tested.eval.mean_ce());
        if loss.is_finite() && test_ce.is_finite() {
            return Ok(());
        }
        Err(TrainError::Invalid(format!(
            "classification epoch {epoch}: the loss is not finite (training {loss}, test \
             {test_ce}); the run diverged, try a lower learning rate"
        )))
    }

    fn improved(&mut self, _epoch: usize, tested: &Tested) -> bool {
        self.record.best_accuracy.is_none_or(|b| tested.overall > b)
    }

    fn metrics(
        &self,
        epoch: usize,
        trained: &StepStats,
        tested: &Tested,
        best: bool,
        timing: EpochTiming,
    ) -> ClassifyEpochMetrics {
        ClassifyEpochMetrics {
            epoch,
            learning_rate: self.config.learning_rate(epoch),
            train_loss: trained.mean_loss(),
            train_accuracy: trained.accuracy(),
            test_ce: tested.eval.mean_ce(),
            test_overall_accuracy: tested.overall,
            test_class_mean_accuracy: tested.class_mean,
            clouds: trained.samples as usize,
            seconds: timing.seconds,
            clouds_per_s: trained.samples as f64 / timing.train_seconds,
            best,
        }
    }

    fn export(&self, dir: &Path, metrics: &ClassifyEpochMetrics) -> Result<()> {
        let config = self.config;
        let card = ClassifierCard {
            format: CLASSIFIER_EXPORT_FORMAT.into(),
            classifier: config.classifier.clone(),
            class_names: self.record.class_names.clone(),
            points: config.points,
            epoch: metrics.epoch,
            test_overall_accuracy: metrics.test_overall_accuracy,
            test_class_mean_accuracy: metrics.test_class_mean_accuracy,
            seed: config.seed,
            written_by: format!("pam-train {}", env!("CARGO_PKG_VERSION")),
        };
        std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
        pam_infer::weights::native::save_module(
            &self.trainer.model().valid(),
            &dir.join(CLASSIFIER_FILE),
        )?;
        let json = serde_json::to_vec_pretty(&card).expect("cards serialise");
        scenes::io::write_atomic(&dir.join(CLASSIFIER_CARD_FILE), &json)?;
        Ok(())
    }

    fn record(&mut self, epoch: usize, metrics: &ClassifyEpochMetrics, best: bool) {
        tracing::info!(
            epoch,
            train_loss = metrics.train_loss,
            test_oa = metrics.test_overall_accuracy,
            test_macc = metrics.test_class_mean_accuracy,
            best,
            "classification epoch done"
        );
        if best {
            self.record.best_epoch = Some(epoch);
            self.record.best_accuracy = Some(metrics.test_overall_accuracy);
        }
        self.record.history.push(metrics.clone());
    }

    fn state(&self) -> ClassifyRecord {
        self.record.clone()
    }

    fn save(&self, dir: &Path) -> Result<()> {
        self.trainer.save(dir)
    }
}
