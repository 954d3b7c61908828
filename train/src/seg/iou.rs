//! Validation scores of a segmentation: the pixel confusion matrix, and from it the pixel
//! accuracy and the intersection over union of every class.
//!
//! A class that is absent from both the labels and the predictions has no IoU (`None`, not 0
//! or 1): nothing was there to find and nothing was found, so it says nothing about the
//! network, and the mean IoU is taken over the classes that have one.

/// Pixel counts by (true class, predicted class).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Confusion {
    classes: usize,
    /// `counts[truth * classes + predicted]`.
    counts: Vec<u64>,
}

impl Confusion {
    /// An empty matrix over `classes` classes (background included).
    pub fn new(classes: usize) -> Self {
        Confusion {
            classes,
            counts: vec![0; classes * classes],
        }
    }

    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Counts one image: `truth` and `predicted` are class indices of the same pixels.
    /// Panics on different lengths or a class out of range.
    pub fn add<T: Copy + Into<i64>, P: Copy + Into<i64>>(&mut self, truth: &[T], predicted: &[P]) {
        assert_eq!(
            truth.len(),
            predicted.len(),
            "as many predictions as labels"
        );
        let c = self.classes as i64;
        for (&t, &p) in truth.iter().zip(predicted) {
            let (t, p) = (t.into(), p.into());
            assert!(
                (0..c).contains(&t) && (0..c).contains(&p),
                "class out of range: truth {t}, predicted {p}, {c} classes"
            );
            self.counts[(t * c + p) as usize] += 1;
        }
    }

    /// Adds another matrix of the same classes.
    pub fn merge(&mut self, other: &Confusion) {
        assert_eq!(
            self.classes, other.classes,
            "confusions of the same classes"
        );
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    /// Pixels of true class `t` predicted as `p`.
    pub fn count(&self, t: usize, p: usize) -> u64 {
        self.counts[t * self.classes + p]
    }

    /// Pixels counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Pixels predicted right, over all pixels (`None` before any pixel).
    pub fn pixel_accuracy(&self) -> Option<f64> {
        let total = self.total();
        let right: u64 = (0..self.classes).map(|k| self.count(k, k)).sum();
        (total > 0).then(|| right as f64 / total as f64)
    }

    /// `TP / (TP + FP + FN)` of class `k`; `None` when the class is neither in the labels nor
    /// in the predictions.
    pub fn iou(&self, k: usize) -> Option<f64> {
        let tp = self.count(k, k);
        let truth: u64 = (0..self.classes).map(|p| self.count(k, p)).sum();
        let predicted: u64 = (0..self.classes).map(|t| self.count(t, k)).sum();
        let union = truth + predicted - tp;
        (union > 0).then(|| tp as f64 / union as f64)
    }

    /// The IoU of every class, background (class 0) first.
    pub fn per_class_iou(&self) -> Vec<Option<f64>> {
        (0..self.classes).map(|k| self.iou(k)).collect()
    }

    /// The mean IoU of the classes that have one, background included (`None` if none has).
    pub fn mean_iou(&self) -> Option<f64> {
        mean_of_present(&self.per_class_iou())
    }

    /// The mean IoU of the object classes that have one (background left out).
    pub fn mean_object_iou(&self) -> Option<f64> {
        mean_of_present(&self.per_class_iou()[1.min(self.classes)..])
    }
}

fn mean_of_present(values: &[Option<f64>]) -> Option<f64> {
    let present: Vec<f64> = values.iter().flatten().copied().collect();
    (!present.is_empty()).then(|| present.iter().sum::<f64>() / present.len() as f64)
}
