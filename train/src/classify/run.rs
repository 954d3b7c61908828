//! A classification training run from start to end: epochs over a seeded shuffle, the test
//! split scored after each, a metrics line per epoch, a checkpoint per epoch, the best network
//! (highest test overall accuracy) exported to `best/`, and `--resume`.
//!
//! ModelNet40 has no validation split, and PointNet's and DGCNN's scripts report the best
//! test epoch; `best/` follows them, so its accuracy is an optimistic (test-selected) number,
//! and the last epoch's is the unselected one.
//!
//! Resuming continues exactly: epoch `e` depends only on the checkpoint of epoch `e - 1` and on
//! streams seeded by (seed, e, batch), so N epochs in one go and N - 1 then a resume give the
//! same network, bit for bit.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::prelude::*;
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
use crate::run_dir::{CONFIG_FILE, RunDir, STATE_FILE};
use crate::scores::StepStats;

/// The run folder's `best/`.
pub const BEST_DIR: &str = "best";
/// The card of an exported classifier (`best/classifier.json`).
pub const CLASSIFIER_CARD_FILE: &str = "classifier.json";
/// The card's `format`.
pub const CLASSIFIER_EXPORT_FORMAT: &str = "pam-classifier/1";

/// `state.json` of a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct ClassifyRunState {
    /// The last epoch done.
    epoch: usize,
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
    let config_path = out.join(CONFIG_FILE);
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
    config.validate(&config_path, train.class_count())?;
    let class_names = train.class_names().to_vec();

    let (run, resumed) = if resume {
        let (run, saved): (RunDir, ClassifyTrainingConfig) = RunDir::open(out)?;
        crate::run_dir::check_resume_config(&saved, config, &config_path)?;
        if saved.epochs != config.epochs {
            let json = serde_json::to_vec_pretty(config).expect("configs serialise");
            scenes::io::write_atomic(&config_path, &json)?;
        }
        let resumed = match run.latest_checkpoint::<ClassifyRunState>()? {
            Some((epoch, dir, state)) => {
                if state.class_names != class_names {
                    return Err(TrainError::Config {
                        file: dir.join(STATE_FILE),
                        field: "class_names".into(),
                        message: format!(
                            "the run trains classes {:?}; asked to resume it on {class_names:?}",
                            state.class_names
                        ),
                    });
                }
                run.truncate_metrics_after(epoch)?;
                Some((ClassifyTrainer::load(config, &dir, device)?, state))
            }
            None => None,
        };
        (run, resumed)
    } else {
        (RunDir::create(out, config)?, None)
    };
    let (mut trainer, mut state) = match resumed {
        Some(r) => r,
        None => {
            let state = ClassifyRunState {
                epoch: 0,
                class_names: class_names.clone(),
                best_epoch: None,
                best_accuracy: None,
                history: Vec::new(),
            };
            let init = derive_seed(config.seed, &[INIT_TAG]);
            (ClassifyTrainer::new(config, init, device), state)
        }
    };

    let show = std::io::IsTerminal::is_terminal(&std::io::stderr());
    for epoch in state.epoch + 1..=config.epochs {
        let started = Instant::now();
        let lr = config.learning_rate(epoch);
        let order = epoch_order(train.len(), config.seed, epoch);
        let batches = train_batches(&order, config.batch_size);
        let bar = crate::progress::bar(
            batches.len() as u64,
            show,
            &format!("classify epoch {epoch}/{}", config.epochs),
        );
        let mut stats = StepStats::default();
        for (b, ids) in batches.enumerate() {
            let batch = load_batch(
                train,
                ids,
                config.points,
                Some(AugmentAt {
                    config: &config.augment,
                    seed: config.seed,
                    epoch,
                    batch: b,
                }),
            )?;
            // Dropout draws from burn's generator: reseeded per batch, it draws the same
            // masks after a resume and whatever ran before.
            trainer.device().seed(derive_seed(
                config.seed,
                &[DEVICE_TAG, epoch as u64, b as u64],
            ));
            stats.add(trainer.step(&batch, lr));
            bar.inc(1);
            let rate = stats.samples as f64 / started.elapsed().as_secs_f64();
            bar.set_message(format!(
                "loss {:.4}  acc {:.3}  {rate:.1} clouds/s",
                stats.mean_loss(),
                stats.accuracy()
            ));
        }
        let train_seconds = started.elapsed().as_secs_f64();
        bar.set_message("testing");
        let eval = trainer.evaluate(test)?;
        bar.finish_and_clear();

        let test_ce = eval.mean_ce();
        // A diverged epoch is not checkpointed (NaN is not JSON); the previous checkpoint stays
        // the one to resume from.
        if !(stats.mean_loss().is_finite() && test_ce.is_finite()) {
            return Err(TrainError::Invalid(format!(
                "classification epoch {epoch}: the loss is not finite (training {}, test {test_ce}); \
                 the run diverged, try a lower learning rate",
                stats.mean_loss()
            )));
        }
        let c = &eval.confusion;
        let oa = c.overall_accuracy().expect("the test split has clouds");
        let macc = c.class_mean_accuracy().expect("the test split has clouds");
        let best = state.best_accuracy.is_none_or(|b| oa > b);
        let metrics = ClassifyEpochMetrics {
            epoch,
            learning_rate: lr,
            train_loss: stats.mean_loss(),
            train_accuracy: stats.accuracy(),
            test_ce,
            test_overall_accuracy: oa,
            test_class_mean_accuracy: macc,
            clouds: stats.samples as usize,
            seconds: started.elapsed().as_secs_f64(),
            clouds_per_s: stats.samples as f64 / train_seconds,
            best,
        };
        tracing::info!(
            epoch,
            train_loss = metrics.train_loss,
            test_oa = oa,
            test_macc = macc,
            best,
            "classification epoch done"
        );
        run.log_metrics(&metrics)?;
        // The best network goes out before the checkpoint that records it, so a run killed in
        // between redoes the epoch (identically) and exports again.
        if best {
            let card = ClassifierCard {
                format: CLASSIFIER_EXPORT_FORMAT.into(),
                classifier: config.classifier.clone(),
                class_names: class_names.clone(),
                points: config.points,
                epoch,
                test_overall_accuracy: oa,
                test_class_mean_accuracy: macc,
                seed: config.seed,
                written_by: format!("pam-train {}", env!("CARGO_PKG_VERSION")),
            };
            run.replace_weights(BEST_DIR, |dir| {
                std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
                pam_infer::weights::native::save_module(
                    &trainer.model().valid(),
                    &dir.join(CLASSIFIER_FILE),
                )?;
                let json = serde_json::to_vec_pretty(&card).expect("cards serialise");
                scenes::io::write_atomic(&dir.join(CLASSIFIER_CARD_FILE), &json)?;
                Ok(())
            })?;
            state.best_epoch = Some(epoch);
            state.best_accuracy = Some(oa);
        }
        state.epoch = epoch;
        state.history.push(metrics);
        run.write_checkpoint(epoch, &state, |dir| trainer.save(dir))?;
    }

    let summary = ClassifyRunSummary {
        epochs: state.history,
        best_epoch: state.best_epoch,
        best_dir: state
            .best_epoch
            .map(|_| run.weights_dir(BEST_DIR))
            .unwrap_or_else(PathBuf::new),
        class_names,
    };
    eprintln!("{summary}");
    Ok(summary)
}
