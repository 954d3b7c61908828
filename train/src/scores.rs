//! The scores the classification and segmentation runs share: running loss and accuracy
//! counts of training steps ([`StepStats`]), and evaluation passes ([`Evaluation`]) with
//! their confusion counts by (true class, predicted class), from which come overall and
//! class-mean accuracy for classification (PointNet's and DGCNN's evaluations), pixel accuracy
//! and per-class IoU for segmentation. A sample is a cloud or a pixel.
//!
//! A class that is absent from both the labels and the predictions has no IoU (`None`, not 0
//! or 1), and a class without samples has no accuracy: nothing was there to find, so it says
//! nothing about the network, and the means are taken over the classes that have one.

use serde::{Deserialize, Serialize};

/// Counts by (true class, predicted class): `counts[truth * classes + predicted]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    classes: usize,
    counts: Vec<u64>,
}

impl Confusion {
    /// An empty matrix over `classes` classes (for segmentation, background included).
    pub fn new(classes: usize) -> Self {
        Confusion {
            classes,
            counts: vec![0; classes * classes],
        }
    }

    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Counts one sample of class `truth` predicted as `predicted`.
    ///
    /// # Panics
    /// When either is not below [`Confusion::classes`].
    pub fn add(&mut self, truth: usize, predicted: usize) {
        assert!(
            truth < self.classes && predicted < self.classes,
            "class {truth} predicted as {predicted}: expected both below {}",
            self.classes
        );
        self.counts[truth * self.classes + predicted] += 1;
    }

    /// Counts every `(truth, predicted)` pair: the clouds of a batch, the pixels of an image.
    ///
    /// # Panics
    /// On different lengths, or a class that is negative or not below [`Confusion::classes`].
    pub fn add_all<T, P>(&mut self, truth: &[T], predicted: &[P])
    where
        T: Copy + TryInto<usize> + std::fmt::Debug,
        P: Copy + TryInto<usize> + std::fmt::Debug,
    {
        assert_eq!(truth.len(), predicted.len(), "one prediction per label");
        for (&t, &p) in truth.iter().zip(predicted) {
            match (t.try_into(), p.try_into()) {
                (Ok(t), Ok(p)) => self.add(t, p),
                _ => panic!(
                    "class {t:?} predicted as {p:?}: expected both below {}",
                    self.classes
                ),
            }
        }
    }

    /// Adds another matrix of the same classes.
    pub fn merge(&mut self, other: &Confusion) {
        assert_eq!(
            self.classes, other.classes,
            "confusions of different classes"
        );
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    /// Samples of class `truth` predicted as `predicted`.
    pub fn count(&self, truth: usize, predicted: usize) -> u64 {
        self.counts[truth * self.classes + predicted]
    }

    /// Samples counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Samples predicted as their class.
    pub fn correct(&self) -> u64 {
        (0..self.classes).map(|c| self.count(c, c)).sum()
    }

    /// Samples of class `truth`.
    pub fn class_total(&self, truth: usize) -> u64 {
        (0..self.classes).map(|p| self.count(truth, p)).sum()
    }

    /// Samples predicted as `predicted`.
    pub fn predicted_total(&self, predicted: usize) -> u64 {
        (0..self.classes).map(|t| self.count(t, predicted)).sum()
    }

    /// Right samples over all samples (overall or pixel accuracy); `None` before any.
    pub fn overall_accuracy(&self) -> Option<f64> {
        let total = self.total();
        (total > 0).then(|| self.correct() as f64 / total as f64)
    }

    /// Each class's accuracy (its right samples over its samples); `None` for a class without
    /// samples.
    pub fn per_class_accuracy(&self) -> Vec<Option<f64>> {
        (0..self.classes)
            .map(|c| {
                let n = self.class_total(c);
                (n > 0).then(|| self.count(c, c) as f64 / n as f64)
            })
            .collect()
    }

    /// The mean of the per-class accuracies over the classes that have samples; `None` before
    /// any.
    pub fn class_mean_accuracy(&self) -> Option<f64> {
        mean_of_present(&self.per_class_accuracy())
    }

    /// `TP / (TP + FP + FN)` of class `k`; `None` when the class is neither in the labels nor
    /// in the predictions.
    pub fn iou(&self, k: usize) -> Option<f64> {
        let tp = self.count(k, k);
        let union = self.class_total(k) + self.predicted_total(k) - tp;
        (union > 0).then(|| tp as f64 / union as f64)
    }

    /// The IoU of every class, class 0 (segmentation's background) first.
    pub fn per_class_iou(&self) -> Vec<Option<f64>> {
        (0..self.classes).map(|k| self.iou(k)).collect()
    }

    /// The mean IoU of the classes that have one, background included (`None` if none has).
    pub fn mean_iou(&self) -> Option<f64> {
        mean_of_present(&self.per_class_iou())
    }

    /// The mean IoU of the classes after class 0 (the objects, background left out).
    pub fn mean_object_iou(&self) -> Option<f64> {
        mean_of_present(&self.per_class_iou()[1.min(self.classes)..])
    }
}

fn mean_of_present(values: &[Option<f64>]) -> Option<f64> {
    let present: Vec<f64> = values.iter().flatten().copied().collect();
    (!present.is_empty()).then(|| present.iter().sum::<f64>() / present.len() as f64)
}

/// Loss and accuracy counts of training steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    /// Sum over samples of the loss (each step's mean loss times its samples).
    pub loss_sum: f64,
    pub samples: u64,
    /// Samples whose highest logit is their class (before the step).
    pub correct: u64,
}

impl StepStats {
    pub fn add(&mut self, other: StepStats) {
        self.loss_sum += other.loss_sum;
        self.samples += other.samples;
        self.correct += other.correct;
    }

    /// Mean loss per sample (NaN before any).
    pub fn mean_loss(&self) -> f64 {
        self.loss_sum / self.samples as f64
    }

    /// Fraction of samples right (NaN before any).
    pub fn accuracy(&self) -> f64 {
        self.correct as f64 / self.samples as f64
    }
}

/// An evaluation pass: the summed plain cross-entropy (nats; no smoothing, no regulariser)
/// and the confusion counts.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub ce_sum: f64,
    pub confusion: Confusion,
}

impl Evaluation {
    /// Mean cross-entropy per sample (NaN before any).
    pub fn mean_ce(&self) -> f64 {
        self.ce_sum / self.confusion.total() as f64
    }
}
