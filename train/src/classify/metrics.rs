//! Classification scores: the confusion counts of a pass, overall accuracy (right clouds over
//! all clouds) and class-mean accuracy (the mean of the per-class accuracies), the two numbers
//! PointNet's and DGCNN's evaluations report.

use serde::{Deserialize, Serialize};

/// Confusion counts: `counts[truth * classes + predicted]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    classes: usize,
    counts: Vec<u64>,
}

impl Confusion {
    pub fn new(classes: usize) -> Self {
        Confusion {
            classes,
            counts: vec![0; classes * classes],
        }
    }

    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Counts one cloud of class `truth` predicted as `predicted`.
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

    /// Counts every `(truth, predicted)` pair.
    pub fn add_all(&mut self, truth: &[usize], predicted: &[usize]) {
        assert_eq!(truth.len(), predicted.len(), "one prediction per cloud");
        for (&t, &p) in truth.iter().zip(predicted) {
            self.add(t, p);
        }
    }

    /// Adds another pass's counts (same classes).
    pub fn merge(&mut self, other: &Confusion) {
        assert_eq!(
            self.classes, other.classes,
            "confusions of different classes"
        );
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    /// Clouds of class `truth` predicted as `predicted`.
    pub fn count(&self, truth: usize, predicted: usize) -> u64 {
        self.counts[truth * self.classes + predicted]
    }

    /// Clouds counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Clouds predicted as their class.
    pub fn correct(&self) -> u64 {
        (0..self.classes).map(|c| self.count(c, c)).sum()
    }

    /// Clouds of class `truth`.
    pub fn class_total(&self, truth: usize) -> u64 {
        (0..self.classes).map(|p| self.count(truth, p)).sum()
    }

    /// Right clouds over all clouds; `None` before any.
    pub fn overall_accuracy(&self) -> Option<f64> {
        let total = self.total();
        (total > 0).then(|| self.correct() as f64 / total as f64)
    }

    /// Each class's accuracy (its right clouds over its clouds); `None` for a class without
    /// clouds.
    pub fn per_class_accuracy(&self) -> Vec<Option<f64>> {
        (0..self.classes)
            .map(|c| {
                let n = self.class_total(c);
                (n > 0).then(|| self.count(c, c) as f64 / n as f64)
            })
            .collect()
    }

    /// The mean of the per-class accuracies over the classes that have clouds; `None` before
    /// any.
    pub fn class_mean_accuracy(&self) -> Option<f64> {
        let seen: Vec<f64> = self.per_class_accuracy().into_iter().flatten().collect();
        (!seen.is_empty()).then(|| seen.iter().sum::<f64>() / seen.len() as f64)
    }
}
