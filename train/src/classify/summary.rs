//! What a finished classification run reports: every epoch's scores, which one was best and
//! where its network is, and a short table for the terminal.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;

/// One metrics line: an epoch's training and test scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassifyEpochMetrics {
    pub epoch: usize,
    pub learning_rate: f64,
    /// Mean training loss per cloud (smoothed cross-entropy plus the regulariser), before
    /// each step.
    pub train_loss: f64,
    pub train_accuracy: f64,
    /// Mean plain cross-entropy per test cloud.
    pub test_ce: f64,
    pub test_overall_accuracy: f64,
    pub test_class_mean_accuracy: f64,
    /// Training clouds of the epoch (whole batches).
    pub clouds: usize,
    /// Wall time of the epoch, training and test (seconds).
    pub seconds: f64,
    /// Training clouds per second.
    pub clouds_per_s: f64,
    /// The highest test overall accuracy so far (exported to `best/`).
    pub best: bool,
}

/// The outcome of [`super::run_classify_training`].
#[derive(Debug, Clone, PartialEq)]
pub struct ClassifyRunSummary {
    /// Every epoch of the run so far, resumed ones included.
    pub epochs: Vec<ClassifyEpochMetrics>,
    /// The epoch of the highest test overall accuracy.
    pub best_epoch: Option<usize>,
    /// The exported best network (`best/`; empty when no epoch ran).
    pub best_dir: PathBuf,
    pub class_names: Vec<String>,
}

impl ClassifyRunSummary {
    /// The metrics of the best epoch.
    pub fn best(&self) -> Option<&ClassifyEpochMetrics> {
        let best = self.best_epoch?;
        self.epochs.iter().find(|m| m.epoch == best)
    }

    /// The metrics of the last epoch.
    pub fn last(&self) -> Option<&ClassifyEpochMetrics> {
        self.epochs.last()
    }
}

impl fmt::Display for ClassifyRunSummary {
    /// The epochs that improved the test accuracy and the last few, then the best and last
    /// epochs' accuracies (the best one is selected on the test split: see the run's docs).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:>6} {:>9} {:>10} {:>9} {:>8} {:>8} {:>9}",
            "epoch", "lr", "train loss", "train acc", "test OA", "test mA", "clouds/s"
        )?;
        for m in crate::learner::table_rows(&self.epochs, |m| m.best) {
            writeln!(
                f,
                "{:>6} {:>9.2e} {:>10.4} {:>9.3} {:>8.3} {:>8.3} {:>9.1}{}",
                m.epoch,
                m.learning_rate,
                m.train_loss,
                m.train_accuracy,
                m.test_overall_accuracy,
                m.test_class_mean_accuracy,
                m.clouds_per_s,
                if Some(m.epoch) == self.best_epoch {
                    "  <- best"
                } else {
                    ""
                }
            )?;
        }
        match (self.best(), self.last()) {
            (Some(best), Some(last)) => {
                writeln!(
                    f,
                    "best test epoch {}: OA {:.2} %, class-mean {:.2} % (selected on the test \
                     split, as the originals report); last epoch {}: OA {:.2} %, class-mean {:.2} %",
                    best.epoch,
                    100.0 * best.test_overall_accuracy,
                    100.0 * best.test_class_mean_accuracy,
                    last.epoch,
                    100.0 * last.test_overall_accuracy,
                    100.0 * last.test_class_mean_accuracy
                )?;
                write!(f, "best network: {}", self.best_dir.display())
            }
            _ => write!(f, "no epoch ran"),
        }
    }
}
