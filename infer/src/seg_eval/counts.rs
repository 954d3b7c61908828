//! The arithmetic of the segmentation metrics: pixel counts per label, and whether a
//! ground-truth instance is found among the predicted instance regions.

use image::GrayImage;

use crate::error::{InferError, Result};
use crate::segmentation::{InstanceRegion, LabelMap};

/// The share of its pixels a predicted region must share with a ground-truth visible mask,
/// as intersection over union, for the instance to count as found.
pub const INSTANCE_FOUND_IOU: f64 = 0.5;

/// Pixel counts per label (0 = background, `k` = the network's class `k`), summed over frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PixelCounts {
    /// Pixels where both the prediction and the truth are the label.
    pub intersection: Vec<u64>,
    /// Pixels predicted as the label.
    pub predicted: Vec<u64>,
    /// Pixels whose truth is the label.
    pub truth: Vec<u64>,
    /// Every pixel seen.
    pub pixels: u64,
}

impl PixelCounts {
    /// Counts for labels `0..labels`.
    pub fn new(labels: usize) -> Self {
        PixelCounts {
            intersection: vec![0; labels],
            predicted: vec![0; labels],
            truth: vec![0; labels],
            pixels: 0,
        }
    }

    /// Adds one frame. The maps must have one size, and every label must be below the number
    /// of labels counted.
    pub fn add(&mut self, predicted: &LabelMap, truth: &LabelMap) -> Result<()> {
        if (predicted.width, predicted.height) != (truth.width, truth.height) {
            return Err(InferError::Invalid(format!(
                "the predicted label map is {}x{}, the ground truth {}x{}",
                predicted.width, predicted.height, truth.width, truth.height
            )));
        }
        let n = self.truth.len();
        for (&p, &t) in predicted.labels.iter().zip(&truth.labels) {
            let (p, t) = (p as usize, t as usize);
            if p >= n || t >= n {
                return Err(InferError::Invalid(format!(
                    "label {} in a label map, but only labels 0..{n} are counted",
                    p.max(t)
                )));
            }
            self.predicted[p] += 1;
            self.truth[t] += 1;
            if p == t {
                self.intersection[p] += 1;
            }
        }
        self.pixels += truth.labels.len() as u64;
        Ok(())
    }

    /// Intersection over union of `label`: `None` when neither the prediction nor the truth
    /// has a pixel of it (no evidence either way).
    pub fn iou(&self, label: usize) -> Option<f64> {
        let union = self.predicted[label] + self.truth[label] - self.intersection[label];
        (union > 0).then(|| self.intersection[label] as f64 / union as f64)
    }

    /// The mean IoU over the object labels (1 and up) that have one; background is excluded,
    /// because it covers most of a frame and would lift the mean of any network.
    pub fn mean_object_iou(&self) -> Option<f64> {
        let ious: Vec<f64> = (1..self.truth.len()).filter_map(|l| self.iou(l)).collect();
        (!ious.is_empty()).then(|| ious.iter().sum::<f64>() / ious.len() as f64)
    }

    /// The share of all pixels (background included) whose predicted label is the truth.
    pub fn pixel_accuracy(&self) -> Option<f64> {
        let correct: u64 = self.intersection.iter().sum();
        (self.pixels > 0).then(|| correct as f64 / self.pixels as f64)
    }
}

/// Intersection over union of two masks of one size (non-zero = inside); 0 when both are
/// empty.
pub fn mask_iou(a: &GrayImage, b: &GrayImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions(), "masks of different sizes");
    let (mut inter, mut union) = (0u64, 0u64);
    for (x, y) in a.as_raw().iter().zip(b.as_raw()) {
        let (x, y) = (*x > 0, *y > 0);
        inter += u64::from(x && y);
        union += u64::from(x || y);
    }
    if union == 0 {
        0.0
    } else {
        inter as f64 / union as f64
    }
}

/// The best IoU of the visible mask `truth` with the predicted regions of label `label`
/// (0 when there is none).
pub fn best_region_iou(truth: &GrayImage, label: u8, regions: &[InstanceRegion]) -> f64 {
    regions
        .iter()
        .filter(|r| r.class == label)
        .map(|r| mask_iou(truth, &r.mask))
        .fold(0.0, f64::max)
}

/// Whether a ground-truth instance is found: some predicted region of its label has an IoU of
/// at least [`INSTANCE_FOUND_IOU`] with its visible mask. Visible masks of one frame do not
/// overlap, and a region at IoU 0.5 or more with one of them holds more than half of its own
/// pixels in it, so a region cannot be credited to two instances (short of an exact tie).
pub fn instance_found(truth: &GrayImage, label: u8, regions: &[InstanceRegion]) -> bool {
    best_region_iou(truth, label, regions) >= INSTANCE_FOUND_IOU
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(w: u32, labels: &[u8]) -> LabelMap {
        LabelMap::new(w, labels.len() as u32 / w, labels.to_vec()).unwrap()
    }

    #[test]
    fn iou_mean_and_pixel_accuracy_on_a_hand_built_pair() {
        // 4x2 frame, labels 0..3.
        // truth:     0 1 1 2 / 0 1 1 2
        // predicted: 0 1 2 2 / 1 1 0 2
        let truth = map(4, &[0, 1, 1, 2, 0, 1, 1, 2]);
        let predicted = map(4, &[0, 1, 2, 2, 1, 1, 0, 2]);
        let mut c = PixelCounts::new(3);
        c.add(&predicted, &truth).unwrap();
        // Background: truth {0, 4}, predicted {0, 6}: 1 / 3.
        assert_eq!(c.iou(0), Some(1.0 / 3.0));
        // Class 1: truth {1, 2, 5, 6}, predicted {1, 4, 5}: intersection 2, union 5.
        assert_eq!(c.iou(1), Some(2.0 / 5.0));
        // Class 2: truth {3, 7}, predicted {2, 3, 7}: 2 / 3.
        assert_eq!(c.iou(2), Some(2.0 / 3.0));
        // The mean leaves the background out.
        let mean = c.mean_object_iou().unwrap();
        assert!((mean - (0.4 + 2.0 / 3.0) / 2.0).abs() < 1e-12, "{mean}");
        // Correct: pixels 0, 1, 3, 5, 7 of 8.
        assert_eq!(c.pixel_accuracy(), Some(5.0 / 8.0));
        // A second frame adds up.
        c.add(&truth, &truth).unwrap();
        assert_eq!(c.pixel_accuracy(), Some(13.0 / 16.0));
        assert_eq!(c.iou(2), Some(4.0 / 5.0));
    }

    #[test]
    fn a_label_absent_from_both_has_no_iou_and_does_not_enter_the_mean() {
        let truth = map(2, &[0, 1, 0, 1]);
        let mut c = PixelCounts::new(4);
        c.add(&truth, &truth).unwrap();
        assert_eq!(c.iou(1), Some(1.0));
        assert_eq!(c.iou(2), None);
        assert_eq!(c.iou(3), None);
        assert_eq!(c.mean_object_iou(), Some(1.0));
        // A label predicted but never true has IoU 0 and pulls the mean down.
        c.add(&map(2, &[3, 1, 0, 1]), &truth).unwrap();
        assert_eq!(c.iou(3), Some(0.0));
        assert_eq!(c.mean_object_iou(), Some(0.5));
        assert_eq!(PixelCounts::new(2).pixel_accuracy(), None);
    }

    #[test]
    fn maps_of_different_sizes_or_unknown_labels_are_errors() {
        let mut c = PixelCounts::new(2);
        let err = c.add(&map(2, &[0, 0]), &map(1, &[0, 0])).unwrap_err();
        assert!(err.to_string().contains("2x1"), "{err}");
        let err = c.add(&map(2, &[0, 5]), &map(2, &[0, 0])).unwrap_err();
        assert!(err.to_string().contains("label 5"), "{err}");
    }

    fn mask(w: u32, h: u32, inside: impl Fn(u32, u32) -> bool) -> GrayImage {
        GrayImage::from_fn(w, h, |u, v| {
            image::Luma([if inside(u, v) { 255 } else { 0 }])
        })
    }

    #[test]
    fn an_instance_is_found_at_iou_one_half_and_not_below() {
        // Truth: columns 0..4 of a 10x1 strip.
        let truth = mask(10, 1, |u, _| u < 4);
        let region = |from: u32, to: u32, class: u8| InstanceRegion {
            class,
            mask: mask(10, 1, |u, _| (from..to).contains(&u)),
            pixels: (to - from) as usize,
        };
        // Columns 0..2: IoU 2 / 4 = 0.5, found.
        assert!(instance_found(&truth, 1, &[region(0, 2, 1)]));
        // Columns 0..6: IoU 4 / 6 found; columns 1..7: 3 / 7 not.
        assert!(instance_found(&truth, 1, &[region(0, 6, 1)]));
        assert!(!instance_found(&truth, 1, &[region(1, 7, 1)]));
        // The best region of the instance's own class counts; another class's does not.
        assert!(instance_found(
            &truth,
            1,
            &[region(1, 7, 1), region(0, 4, 2), region(0, 3, 1)]
        ));
        assert!(!instance_found(&truth, 1, &[region(0, 4, 2)]));
        assert_eq!(best_region_iou(&truth, 1, &[]), 0.0);
        assert_eq!(mask_iou(&truth, &truth), 1.0);
    }
}
