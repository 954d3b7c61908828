//! Estimating every annotated object of a BOP split (what `pam-infer run` does), as a library
//! call: masks from the split's ground-truth visible masks (an oracle segmentation, as
//! pose-only benchmarks use), its boxes, or the weights' segmentation network (what a deployed
//! user without ground truth has), the estimates in BOP results rows.

use std::collections::BTreeSet;

use indicatif::{ProgressBar, ProgressStyle};
use scenes::bop::{BopScene, BopSplit, PoseEstimate};

use crate::error::{InferError, Result};
use crate::pipeline::{ObjectHint, ObjectRequest, PixelBox, PoseEstimator, RgbdFrame};
use crate::segmentation::{InstanceOptions, segment, split_instances};

/// Where each object's pixels come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskSource {
    /// The split's `mask_visib/` PNGs (ground truth).
    Visib,
    /// The visible boxes (`bbox_visib`) of `scene_gt_info.json`: every valid depth inside.
    Box,
    /// The weights' segmentation network: one request per predicted instance region
    /// ([`segmented_requests`]), so a repeated object gets one estimate per instance.
    Segment,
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
/// the hint `masks` names (the visible mask, or the box of `scene_gt_info.json`; none with
/// [`MaskSource::Segment`], so the estimator asks its segmentation network).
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
                hint: hint_for(scene, im_id, gt_id, masks, frame)?,
            })
        })
        .collect()
}

/// One request per instance region the weights' segmentation network finds in `frame`: the
/// label map split by [`split_instances`] (4-connected regions of one class, cut where the
/// frame's depth jumps, small regions dropped), each region's mask as the hint, largest region
/// first (so a caller that keeps only the first request of an object keeps its largest
/// region). Fails when the weights have no segmentation network.
pub fn segmented_requests(
    estimator: &PoseEstimator,
    frame: &RgbdFrame,
    options: &InstanceOptions,
) -> Result<Vec<ObjectRequest>> {
    let net = estimator.weights.segmentation.as_ref().ok_or_else(|| {
        InferError::Invalid(
            "--masks segment needs weights with a segmentation network (card \"segmentation\")"
                .into(),
        )
    })?;
    let labels = segment(
        net,
        estimator.weights.segmentation_scale(),
        frame.rgb(),
        &estimator.device,
    );
    let objects = &estimator.weights.card.objects;
    Ok(split_instances(&labels, Some(frame.depth_mm()), options)?
        .into_iter()
        .filter_map(|region| {
            // Label k + 1 is class index k of the card.
            objects
                .get(usize::from(region.class) - 1)
                .map(|o| ObjectRequest {
                    obj_id: o.obj_id,
                    hint: Some(ObjectHint::Mask(region.mask)),
                })
        })
        .collect())
}

fn hint_for(
    scene: &BopScene,
    im_id: u32,
    gt_id: usize,
    masks: MaskSource,
    frame: &RgbdFrame,
) -> Result<Option<ObjectHint>> {
    Ok(Some(match masks {
        MaskSource::Segment => return Ok(None),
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
    }))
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
        if run.masks == MaskSource::Segment {
            // No ground truth is read: the network's instances are the objects, split with
            // the default thresholds.
            requests = segmented_requests(estimator, &frame, &InstanceOptions::default())?;
        } else {
            for (gt_id, gt) in scene.gt(im_id).iter().enumerate() {
                if !known.contains(&gt.obj_id) {
                    counts.unknown_objects += 1;
                    continue;
                }
                requests.push(ObjectRequest {
                    obj_id: gt.obj_id,
                    hint: hint_for(scene, im_id, gt_id, run.masks, &frame)?,
                });
            }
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
