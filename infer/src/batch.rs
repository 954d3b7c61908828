//! Estimating every annotated object of a BOP split (what `pam-infer run` does), as a library
//! call: masks from the split's ground-truth visible masks (an oracle segmentation, as
//! pose-only benchmarks use) or its boxes, the estimates in BOP results rows.

use std::collections::BTreeSet;

use indicatif::{ProgressBar, ProgressStyle};
use scenes::bop::{BopScene, BopSplit, PoseEstimate};

use crate::error::{InferError, Result};
use crate::pipeline::{ObjectHint, ObjectRequest, PixelBox, PoseEstimator, RgbdFrame};

/// Where each object's pixels come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskSource {
    /// The split's `mask_visib/` PNGs (ground truth).
    Visib,
    /// The visible boxes (`bbox_visib`) of `scene_gt_info.json`: every valid depth inside.
    Box,
}

/// Which images of a split to estimate, and how.
#[derive(Debug, Clone)]
pub struct SplitRun {
    pub masks: MaskSource,
    /// Only this scene.
    pub scene: Option<u32>,
    /// Stop after this many images.
    pub max_images: Option<usize>,
    /// Images already done (skipped), `(scene_id, im_id)`.
    pub done: BTreeSet<(u32, u32)>,
    pub progress: bool,
}

/// Counts for the summary line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SplitRunCounts {
    pub images: usize,
    pub estimated: usize,
    pub not_estimated: usize,
    /// Annotated objects the weights have no class for.
    pub unknown_objects: usize,
}

/// The `(scene_id, im_id)` pairs `run` would visit, in order.
pub fn split_images(split: &BopSplit, run: &SplitRun) -> Result<Vec<(u32, u32)>> {
    let mut images = Vec::new();
    for scene_id in split.scene_ids()? {
        if run.scene.is_some_and(|s| s != scene_id) {
            continue;
        }
        for im_id in split.scene(scene_id)?.image_ids() {
            if !run.done.contains(&(scene_id, im_id)) {
                images.push((scene_id, im_id));
            }
        }
    }
    if let Some(max) = run.max_images {
        images.truncate(max);
    }
    Ok(images)
}

/// One request per annotated object of image `im_id`, in `scene_gt.json`'s order, each with
/// the hint `masks` names (the visible mask, or the box of `scene_gt_info.json`).
pub fn annotated_requests(
    scene: &BopScene,
    im_id: u32,
    masks: MaskSource,
    frame: &RgbdFrame,
) -> Result<Vec<ObjectRequest>> {
    scene
        .gt(im_id)
        .iter()
        .enumerate()
        .map(|(gt_id, gt)| {
            Ok(ObjectRequest {
                obj_id: gt.obj_id,
                hint: Some(hint_for(scene, im_id, gt_id, masks, frame)?),
            })
        })
        .collect()
}

fn hint_for(
    scene: &BopScene,
    im_id: u32,
    gt_id: usize,
    masks: MaskSource,
    frame: &RgbdFrame,
) -> Result<ObjectHint> {
    Ok(match masks {
        MaskSource::Visib => ObjectHint::Mask(scene.load_mask_visib(im_id, gt_id)?),
        MaskSource::Box => {
            let info = scene
                .gt_info(im_id)
                .and_then(|i| i.get(gt_id))
                .ok_or_else(|| {
                    InferError::Invalid(format!(
                        "scene {} image {im_id}: --masks box needs scene_gt_info.json",
                        scene.scene_id()
                    ))
                })?;
            match PixelBox::from_bop_bbox(info.bbox_visib, frame.width(), frame.height()) {
                Some(b) => ObjectHint::Box(b),
                None => ObjectHint::Mask(image::GrayImage::new(frame.width(), frame.height())),
            }
        }
    })
}

/// Estimates the annotated objects of `images` (from [`split_images`]); `flush` is called
/// with all estimates so far after every `flush_every` images (to rewrite a results file).
pub fn run_split(
    estimator: &PoseEstimator,
    split: &BopSplit,
    images: &[(u32, u32)],
    run: &SplitRun,
    estimates: &mut Vec<PoseEstimate>,
    flush_every: usize,
    mut flush: impl FnMut(&[PoseEstimate]) -> Result<()>,
) -> Result<SplitRunCounts> {
    let known: BTreeSet<u32> = estimator
        .weights
        .card
        .objects
        .iter()
        .map(|o| o.obj_id)
        .collect();
    let bar = if run.progress {
        ProgressBar::new(images.len() as u64)
    } else {
        ProgressBar::hidden()
    }
    .with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} images, {per_sec}, eta {eta} {msg}")
            .expect("valid template"),
    );
    let mut counts = SplitRunCounts {
        images: images.len(),
        ..Default::default()
    };
    let mut current_scene: Option<BopScene> = None;
    for (count, &(scene_id, im_id)) in images.iter().enumerate() {
        if current_scene
            .as_ref()
            .is_none_or(|s| s.scene_id() != scene_id)
        {
            current_scene = Some(split.scene(scene_id)?);
        }
        let scene = current_scene.as_ref().expect("scene opened above");
        let frame = RgbdFrame::load_bop(scene, im_id)?;
        let mut requests = Vec::new();
        for (gt_id, gt) in scene.gt(im_id).iter().enumerate() {
            if !known.contains(&gt.obj_id) {
                counts.unknown_objects += 1;
                continue;
            }
            requests.push(ObjectRequest {
                obj_id: gt.obj_id,
                hint: Some(hint_for(scene, im_id, gt_id, run.masks, &frame)?),
            });
        }
        for outcome in estimator.estimate(&frame, &requests) {
            match outcome.result {
                Ok(e) => {
                    counts.estimated += 1;
                    estimates.push(PoseEstimate {
                        scene_id,
                        im_id,
                        obj_id: outcome.obj_id,
                        score: e.confidence,
                        pose: e.pose,
                        time_s: outcome.time_s,
                    });
                }
                Err(reason) => {
                    counts.not_estimated += 1;
                    tracing::debug!(scene_id, im_id, obj_id = outcome.obj_id, %reason, "not estimated");
                }
            }
        }
        bar.inc(1);
        if (count + 1) % flush_every.max(1) == 0 {
            flush(estimates)?;
        }
    }
    flush(estimates)?;
    bar.finish_and_clear();
    Ok(counts)
}
