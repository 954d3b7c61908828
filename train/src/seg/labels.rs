//! The segmentation targets: per-pixel labels from a frame's visible instance masks.
//!
//! Label `k + 1` is the run's class `k` (the position of the object in the run's object list,
//! as `ModelCard.segmentation` reads it); 0 is the background, and so is every instance of an
//! object the run does not train.

use std::collections::HashMap;

use pam_infer::segmentation::LabelMap;
use scenes::AnnotatedFrame;

use crate::error::{Result, TrainError};

/// Object id -> class index, from the run's object list (class `k` = `objects[k]`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClassMap {
    objects: Vec<u32>,
    index: HashMap<u32, usize>,
}

impl ClassMap {
    /// The classes of `objects`, in that order. At most 255 (labels are 8-bit, 0 is the
    /// background), none twice.
    pub fn new(objects: &[u32]) -> Result<Self> {
        if objects.is_empty() || objects.len() > 255 {
            return Err(TrainError::Invalid(format!(
                "{} objects: a segmentation run needs 1 to 255",
                objects.len()
            )));
        }
        let mut index = HashMap::new();
        for (k, &id) in objects.iter().enumerate() {
            if index.insert(id, k).is_some() {
                return Err(TrainError::Invalid(format!(
                    "object {id} is listed twice in the run's objects {objects:?}"
                )));
            }
        }
        Ok(ClassMap {
            objects: objects.to_vec(),
            index,
        })
    }

    /// The class index of object `obj_id`, if the run trains it.
    pub fn class_of(&self, obj_id: u32) -> Option<usize> {
        self.index.get(&obj_id).copied()
    }

    /// The label of object `obj_id`: class index + 1, or 0 (background) when not trained.
    pub fn label_of(&self, obj_id: u32) -> u8 {
        self.class_of(obj_id).map_or(0, |k| (k + 1) as u8)
    }

    /// The objects, in class order.
    pub fn objects(&self) -> &[u32] {
        &self.objects
    }

    /// Object classes K (the network has K + 1 outputs).
    pub fn len(&self) -> usize {
        self.objects.len()
    }

    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }
}

/// The label map of `frame`, its size: each pixel takes the label of the instance whose
/// visible mask (non-zero) covers it, 0 where none does.
///
/// Visible masks do not overlap in consistent data. Where they do, the first instance in the
/// frame's order decides, even when its object is not trained (its pixel is then background):
/// a pixel belongs to one instance, and the frame's order is the only tie-break the data gives.
///
/// Panics when a mask does not have the image's size ([`AnnotatedFrame::validate`] checks it).
pub fn label_map(frame: &AnnotatedFrame, classes: &ClassMap) -> LabelMap {
    let (w, h) = frame.rgb.dimensions();
    for (i, object) in frame.objects.iter().enumerate() {
        assert_eq!(
            object.mask_visib.dimensions(),
            (w, h),
            "{}: objects[{i}].mask_visib does not have the image's size",
            frame.source
        );
    }
    let mut labels = vec![0u8; w as usize * h as usize];
    let mut taken = vec![false; labels.len()];
    for object in &frame.objects {
        let label = classes.label_of(object.obj_id);
        for ((l, t), &m) in labels
            .iter_mut()
            .zip(taken.iter_mut())
            .zip(object.mask_visib.as_raw())
        {
            if m != 0 && !*t {
                *l = label;
                *t = true;
            }
        }
    }
    LabelMap::new(w, h, labels).expect("one label per pixel")
}
