//! What a finished segmentation run reports: every epoch's scores, which one was best and
//! where its network is, and a short table for the terminal.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;

/// One metrics line: an epoch's training and validation scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegEpochMetrics {
    pub epoch: usize,
    /// Mean cross-entropy per pixel over the epoch's training steps (before each step).
    pub train_ce: f64,
    pub train_pixel_accuracy: f64,
    /// Mean cross-entropy per pixel on the validation images.
    pub val_ce: f64,
    pub val_pixel_accuracy: Option<f64>,
    /// Mean IoU of the classes present in labels or predictions, background included.
    pub val_mean_iou: Option<f64>,
    /// The same without the background.
    pub val_mean_object_iou: Option<f64>,
    /// IoU per class, background first; `None` for a class neither labelled nor predicted.
    pub val_iou: Vec<Option<f64>>,
    /// Training images of the epoch.
    pub images: usize,
    /// Wall time of the epoch, training and validation (seconds).
    pub seconds: f64,
    /// Training images per second.
    pub images_per_s: f64,
    /// The learning rate of the epoch's last step.
    pub learning_rate: f64,
    /// The lowest validation cross-entropy so far (exported to `best/`).
    pub best: bool,
}

/// The outcome of [`super::run_seg_training`].
#[derive(Debug, Clone, PartialEq)]
pub struct SegRunSummary {
    /// Every epoch of the run so far, resumed ones included.
    pub epochs: Vec<SegEpochMetrics>,
    /// The epoch of the lowest validation cross-entropy.
    pub best_epoch: Option<usize>,
    /// The exported best network (`best/`; empty when no epoch ran).
    pub best_dir: PathBuf,
    /// The objects, class order.
    pub objects: Vec<u32>,
}

impl SegRunSummary {
    /// The metrics of the best epoch.
    pub fn best(&self) -> Option<&SegEpochMetrics> {
        let best = self.best_epoch?;
        self.epochs.iter().find(|m| m.epoch == best)
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.3}"))
}

impl fmt::Display for SegRunSummary {
    /// The epochs that improved the validation CE and the last few, then the best epoch's
    /// IoU per class (`-`: the class was neither labelled nor predicted).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:>6} {:>9} {:>9} {:>9} {:>8} {:>6} {:>8} {:>7}",
            "epoch", "train CE", "train acc", "val CE", "val acc", "mIoU", "obj mIoU", "img/s"
        )?;
        for m in crate::learner::table_rows(&self.epochs, |m| m.best) {
            writeln!(
                f,
                "{:>6} {:>9.4} {:>9.3} {:>9.4} {:>8} {:>6} {:>8} {:>7.2}{}",
                m.epoch,
                m.train_ce,
                m.train_pixel_accuracy,
                m.val_ce,
                opt(m.val_pixel_accuracy),
                opt(m.val_mean_iou),
                opt(m.val_mean_object_iou),
                m.images_per_s,
                if Some(m.epoch) == self.best_epoch {
                    "  <- best"
                } else {
                    ""
                }
            )?;
        }
        match self.best() {
            Some(best) => {
                write!(f, "best epoch {} IoU:", best.epoch)?;
                for (k, iou) in best.val_iou.iter().enumerate() {
                    let name = match k {
                        0 => "background".to_string(),
                        k => format!("obj {}", self.objects[k - 1]),
                    };
                    write!(f, " {name} {}", opt(*iou))?;
                }
                writeln!(f)?;
                write!(f, "best network: {}", self.best_dir.display())
            }
            None => write!(f, "no epoch ran"),
        }
    }
}
