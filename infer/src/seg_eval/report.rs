//! The segmentation report: per-class figures, the means, and its Markdown and JSON forms.

use serde_json::json;

use super::counts::{INSTANCE_FOUND_IOU, PixelCounts};
use crate::segmentation::InstanceOptions;
use crate::weights::card::CardObject;

/// One object class of the network.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassScore {
    /// Its label in the maps (class index + 1).
    pub label: u8,
    pub obj_id: u32,
    pub name: String,
    /// Ground-truth instances with a non-empty visible mask.
    pub instances: usize,
    /// Those found (see [`super::instance_found`]).
    pub found: usize,
}

/// The figures of a segmentation evaluation; built frame by frame by
/// [`SegReport::add_frame`].
#[derive(Debug, Clone, PartialEq)]
pub struct SegReport {
    /// Images evaluated.
    pub images: usize,
    /// Pixel counts per label, summed over the images.
    pub counts: PixelCounts,
    /// The object classes, in class order.
    pub classes: Vec<ClassScore>,
    /// Ground-truth instances whose visible mask is empty (not counted).
    pub invisible_instances: usize,
    /// Ground-truth instances of objects the network has no class for (not counted; their
    /// pixels are background).
    pub unknown_instances: usize,
    /// The instance rule the predicted maps were split with.
    pub options: InstanceOptions,
}

fn percent(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_string(), |x| format!("{:.1} %", 100.0 * x))
}

fn share(found: usize, of: usize) -> Option<f64> {
    (of > 0).then(|| found as f64 / of as f64)
}

impl SegReport {
    /// An empty report over the classes of `objects`.
    pub fn new(objects: &[CardObject], options: InstanceOptions) -> Self {
        SegReport {
            images: 0,
            counts: PixelCounts::new(objects.len() + 1),
            classes: objects
                .iter()
                .enumerate()
                .map(|(i, o)| ClassScore {
                    label: i as u8 + 1,
                    obj_id: o.obj_id,
                    name: o.name.clone(),
                    instances: 0,
                    found: 0,
                })
                .collect(),
            invisible_instances: 0,
            unknown_instances: 0,
            options,
        }
    }

    /// The IoU of an object class (`None` when neither truth nor prediction shows it).
    pub fn iou(&self, class: &ClassScore) -> Option<f64> {
        self.counts.iou(usize::from(class.label))
    }

    /// The IoU of the background.
    pub fn background_iou(&self) -> Option<f64> {
        self.counts.iou(0)
    }

    /// The mean IoU over the object classes that have one, background excluded.
    pub fn mean_iou(&self) -> Option<f64> {
        self.counts.mean_object_iou()
    }

    /// The share of all pixels, background included, labelled correctly.
    pub fn pixel_accuracy(&self) -> Option<f64> {
        self.counts.pixel_accuracy()
    }

    /// Ground-truth instances counted, and those found, over all classes.
    pub fn instances(&self) -> (usize, usize) {
        self.classes
            .iter()
            .fold((0, 0), |(n, f), c| (n + c.instances, f + c.found))
    }

    /// The share of counted instances found (`None` without instances).
    pub fn instances_found(&self) -> Option<f64> {
        let (n, f) = self.instances();
        share(f, n)
    }

    /// The report as a Markdown table and summary lines.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from("# Segmentation\n\n");
        s += &format!(
            "{} images, {} pixels. Instances are the predicted label map's 4-connected regions \
             of one class, cut where neighbouring depths differ by more than {} mm, regions \
             below {} pixels dropped; an instance is found when a region of its class has \
             IoU >= {INSTANCE_FOUND_IOU} with its visible mask.\n\n",
            self.images,
            self.counts.pixels,
            self.options.max_depth_step_mm,
            self.options.min_pixels
        );
        s += "| class | IoU | truth pixels | predicted pixels | instances found |\n";
        s += "|---|---:|---:|---:|---:|\n";
        let row = |name: &str, label: usize, found: String| {
            format!(
                "| {name} | {} | {} | {} | {found} |\n",
                percent(self.counts.iou(label)),
                self.counts.truth[label],
                self.counts.predicted[label],
            )
        };
        s += &row("background", 0, "-".into());
        for c in &self.classes {
            let found = format!(
                "{} of {} ({})",
                c.found,
                c.instances,
                percent(share(c.found, c.instances))
            );
            s += &row(
                &format!("{} (obj_{:06})", c.name, c.obj_id),
                usize::from(c.label),
                found,
            );
        }
        let (n, f) = self.instances();
        s += &format!(
            "| **mean over object classes (background excluded)** | **{}** | | | **{f} of {n} \
             ({})** |\n\n",
            percent(self.mean_iou()),
            percent(self.instances_found())
        );
        s += &format!(
            "Pixel accuracy (all pixels, background included): {}.\n",
            percent(self.pixel_accuracy())
        );
        if self.invisible_instances > 0 {
            s += &format!(
                "{} instances with an empty visible mask are not counted.\n",
                self.invisible_instances
            );
        }
        if self.unknown_instances > 0 {
            s += &format!(
                "{} instances of objects the network has no class for are not counted (their \
                 pixels are background).\n",
                self.unknown_instances
            );
        }
        s
    }

    /// The report as JSON: every figure, with the counts behind it.
    pub fn to_json(&self) -> serde_json::Value {
        let (n, f) = self.instances();
        json!({
            "images": self.images,
            "pixels": self.counts.pixels,
            "pixel_accuracy": self.pixel_accuracy(),
            "mean_iou_objects": self.mean_iou(),
            "mean_iou_excludes_background": true,
            "background": {
                "iou": self.background_iou(),
                "truth_pixels": self.counts.truth[0],
                "predicted_pixels": self.counts.predicted[0],
            },
            "classes": self.classes.iter().map(|c| {
                let l = usize::from(c.label);
                json!({
                    "label": c.label,
                    "obj_id": c.obj_id,
                    "name": c.name,
                    "iou": self.iou(c),
                    "truth_pixels": self.counts.truth[l],
                    "predicted_pixels": self.counts.predicted[l],
                    "intersection_pixels": self.counts.intersection[l],
                    "instances": c.instances,
                    "instances_found": c.found,
                })
            }).collect::<Vec<_>>(),
            "instances": n,
            "instances_found": f,
            "instances_found_share": self.instances_found(),
            "instance_found_iou": INSTANCE_FOUND_IOU,
            "invisible_instances": self.invisible_instances,
            "unknown_instances": self.unknown_instances,
            "instance_rule": {
                "connectivity": 4,
                "min_pixels": self.options.min_pixels,
                "max_depth_step_mm": self.options.max_depth_step_mm,
            },
        })
    }
}
