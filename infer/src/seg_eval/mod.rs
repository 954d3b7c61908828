//! Segmentation metrics on a BOP split: how well a SegNet's label maps match the ground truth
//! built from the split's visible masks (`pam-infer seg-eval`, and callable from Rust with a
//! loaded network).
//!
//! - **Ground truth**: a pixel's class is the class of the object whose visible mask
//!   (`mask_visib/`) covers it, background elsewhere. Where masks overlap the first instance
//!   in `scene_gt.json`'s order wins (BOP's visible masks do not overlap). Objects the network
//!   has no class for are background: the network is right not to label them.
//! - **Per-class IoU**: over all images, pixels where prediction and truth are the class,
//!   over pixels where either is. A class that neither shows has no IoU.
//! - **Mean IoU**: the mean of the object classes' IoUs, background excluded (it covers most
//!   of a frame and would lift the mean of any network); classes without an IoU are left out.
//! - **Pixel accuracy**: the share of all pixels, background included, labelled correctly.
//! - **Instances found**: the predicted label map is split into instance regions
//!   ([`crate::segmentation::split_instances`]: 4-connected pieces, cut where depth jumps,
//!   specks dropped). A ground-truth instance is found when a region of its class has
//!   IoU >= 0.5 ([`INSTANCE_FOUND_IOU`]) with its visible mask. Instances with an empty
//!   visible mask (fully occluded) are not counted.

mod counts;
mod report;

use std::path::Path;

use burn::prelude::*;
use image::{GrayImage, RgbImage};
use indicatif::{ProgressBar, ProgressStyle};
use scenes::bop::{BopScene, BopSplit, layout};

pub use counts::{INSTANCE_FOUND_IOU, PixelCounts, best_region_iou, instance_found, mask_iou};
pub use report::{ClassScore, SegReport};

use crate::error::{InferError, Result};
use crate::model::segnet::SegNet;
use crate::segmentation::{InstanceOptions, LabelMap, segment, split_instances};
use crate::weights::card::CardObject;

/// Which images to evaluate, and the instance rule.
#[derive(Debug, Clone, Default)]
pub struct SegEvalOptions {
    /// Only this scene.
    pub scene: Option<u32>,
    /// Stop after this many images.
    pub max_images: Option<usize>,
    /// How a predicted label map splits into instances.
    pub instances: InstanceOptions,
    /// Show a progress bar.
    pub progress: bool,
}

/// One ground-truth instance of a frame.
#[derive(Debug, Clone)]
pub struct TruthInstance {
    /// Its index in the image's `scene_gt.json` list.
    pub gt_id: usize,
    pub obj_id: u32,
    /// Its label in the network's maps (class index + 1); `None` for an object the network
    /// has no class for.
    pub label: Option<u8>,
    /// The visible mask (255 inside).
    pub mask: GrayImage,
    /// Pixels in the visible mask.
    pub pixels: usize,
}

/// The ground truth of one image, and its inputs.
#[derive(Debug, Clone)]
pub struct SegFrame {
    pub scene_id: u32,
    pub im_id: u32,
    pub rgb: RgbImage,
    /// Depth in millimetres, row-major; `None` when the split has no depth image for it.
    pub depth_mm: Option<Vec<f32>>,
    /// The ground-truth label map (see the module doc).
    pub truth: LabelMap,
    pub instances: Vec<TruthInstance>,
}

/// The label of each card object, checking that the class list is in class order and fits a
/// label map.
fn labels_of(objects: &[CardObject]) -> Result<Vec<(u32, u8)>> {
    if objects.len() > usize::from(u8::MAX) {
        return Err(InferError::Invalid(format!(
            "{} object classes; a label map holds at most 255",
            objects.len()
        )));
    }
    objects
        .iter()
        .enumerate()
        .map(|(i, o)| {
            if o.class_index != i {
                return Err(InferError::Invalid(format!(
                    "the class list is not in class order: entry {i} has class_index {}",
                    o.class_index
                )));
            }
            Ok((o.obj_id, i as u8 + 1))
        })
        .collect()
}

/// Image `im_id` of `scene` with its ground truth for the classes of `objects`.
pub fn load_frame(scene: &BopScene, im_id: u32, objects: &[CardObject]) -> Result<SegFrame> {
    let labels = labels_of(objects)?;
    let rgb = scene.load_rgb(im_id)?;
    let (w, h) = rgb.dimensions();
    let rgb_path = scene.rgb_path(im_id)?;
    let depth_path = layout::depth_path(scene.dir(), im_id);
    let depth_mm = if depth_path.is_file() {
        let depth = scene.load_depth_mm(im_id)?;
        check_size(&depth_path, depth.dimensions(), (w, h), &rgb_path)?;
        Some(depth.into_raw())
    } else {
        None
    };
    let mut truth = vec![0u8; w as usize * h as usize];
    let mut instances = Vec::new();
    for (gt_id, gt) in scene.gt(im_id).iter().enumerate() {
        let mask = scene.load_mask_visib(im_id, gt_id)?;
        let mask_path = layout::mask_visib_path(scene.dir(), im_id, gt_id);
        check_size(&mask_path, mask.dimensions(), (w, h), &rgb_path)?;
        let label = labels
            .iter()
            .find(|(obj_id, _)| *obj_id == gt.obj_id)
            .map(|&(_, l)| l);
        let mut pixels = 0;
        for (t, &m) in truth.iter_mut().zip(mask.as_raw()) {
            if m > 0 {
                pixels += 1;
                if let (0, Some(l)) = (*t, label) {
                    *t = l;
                }
            }
        }
        instances.push(TruthInstance {
            gt_id,
            obj_id: gt.obj_id,
            label,
            mask,
            pixels,
        });
    }
    Ok(SegFrame {
        scene_id: scene.scene_id(),
        im_id,
        rgb,
        depth_mm,
        truth: LabelMap::new(w, h, truth)?,
        instances,
    })
}

fn check_size(file: &Path, found: (u32, u32), expected: (u32, u32), rgb: &Path) -> Result<()> {
    if found == expected {
        return Ok(());
    }
    Err(scenes::Error::format(
        file,
        "image size",
        format!(
            "expected {}x{} pixels (the size of {}), found {}x{}",
            expected.0,
            expected.1,
            rgb.display(),
            found.0,
            found.1
        ),
    )
    .into())
}

/// The `(scene_id, im_id)` pairs of `split` the options select, in order.
pub fn selected_images(split: &BopSplit, options: &SegEvalOptions) -> Result<Vec<(u32, u32)>> {
    let mut images = Vec::new();
    for scene_id in split.scene_ids()? {
        if options.scene.is_some_and(|s| s != scene_id) {
            continue;
        }
        images.extend(
            split
                .scene(scene_id)?
                .image_ids()
                .into_iter()
                .map(|im| (scene_id, im)),
        );
    }
    if let Some(max) = options.max_images {
        images.truncate(max);
    }
    if images.is_empty() {
        return Err(InferError::Invalid(format!(
            "{}: no images to evaluate{} (expected scene folders with scene_gt.json)",
            split.dir().display(),
            options
                .scene
                .map(|s| format!(" in scene {s}"))
                .unwrap_or_default()
        )));
    }
    Ok(images)
}

/// Segments every selected image of `split` with `net` on `device`, frames resized by
/// `input_scale` (the card's [`crate::model::segnet::SegNetConfig::input_scale`]), and scores the label maps
/// against the ground truth. `objects` is the class list (the model card's `objects`: label
/// `k + 1` is `objects[k]`), and the network must have one class per object plus background.
pub fn evaluate_segmentation(
    net: &SegNet,
    input_scale: f64,
    device: &Device,
    objects: &[CardObject],
    split: &BopSplit,
    options: &SegEvalOptions,
) -> Result<SegReport> {
    if net.num_classes() != objects.len() + 1 {
        return Err(InferError::Invalid(format!(
            "the SegNet has {} classes, but the class list has {} objects (expected one class \
             per object plus background)",
            net.num_classes(),
            objects.len()
        )));
    }
    evaluate_split_with(split, objects, options, |frame| {
        Ok(segment(net, input_scale, &frame.rgb, device))
    })
}

/// Scores the label maps `predict` gives for every selected image of `split` (the network's
/// maps in [`evaluate_segmentation`]; any other source, the ground truth included, in tests).
pub fn evaluate_split_with(
    split: &BopSplit,
    objects: &[CardObject],
    options: &SegEvalOptions,
    mut predict: impl FnMut(&SegFrame) -> Result<LabelMap>,
) -> Result<SegReport> {
    labels_of(objects)?;
    let images = selected_images(split, options)?;
    let bar = if options.progress {
        ProgressBar::new(images.len() as u64)
    } else {
        ProgressBar::hidden()
    }
    .with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} images, {per_sec}, eta {eta}")
            .expect("valid template"),
    );
    let mut report = SegReport::new(objects, options.instances);
    let mut scene: Option<BopScene> = None;
    for &(scene_id, im_id) in &images {
        if scene.as_ref().is_none_or(|s| s.scene_id() != scene_id) {
            scene = Some(split.scene(scene_id)?);
        }
        let scene = scene.as_ref().expect("opened above");
        let frame = load_frame(scene, im_id, objects)?;
        let predicted = predict(&frame)?;
        report.add_frame(&frame, &predicted)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(report)
}

impl SegReport {
    /// Adds one frame: its pixels to the counts, its instances to the found tallies.
    pub fn add_frame(&mut self, frame: &SegFrame, predicted: &LabelMap) -> Result<()> {
        self.counts.add(predicted, &frame.truth).map_err(|e| {
            InferError::Invalid(format!(
                "scene {} image {}: {e}",
                frame.scene_id, frame.im_id
            ))
        })?;
        let regions = split_instances(predicted, frame.depth_mm.as_deref(), &self.options)?;
        for instance in &frame.instances {
            let Some(label) = instance.label else {
                self.unknown_instances += 1;
                continue;
            };
            if instance.pixels == 0 {
                self.invisible_instances += 1;
                continue;
            }
            let class = &mut self.classes[usize::from(label) - 1];
            class.instances += 1;
            if instance_found(&instance.mask, label, &regions) {
                class.found += 1;
            }
        }
        self.images += 1;
        Ok(())
    }
}
