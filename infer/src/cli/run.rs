//! `pam-infer run`: estimates the poses of every annotated object of a BOP split and writes a
//! BOP results CSV. Masks come from the split's ground-truth visible masks (`mask_visib/`, an
//! oracle segmentation, as pose-only benchmarks use) or from the boxes in `scene_gt_info.json`.
//! The CSV is rewritten atomically every `--flush-every` images, and `--resume` skips the
//! images it already holds.

use std::collections::BTreeSet;
use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressStyle};
use pam_infer::pipeline::{
    EstimatorOptions, ObjectHint, ObjectRequest, PixelBox, PoseEstimator, RgbdFrame,
};
use pam_infer::{InferError, Result};
use scenes::bop::{BopSplit, PoseEstimate, read_results, write_results};

/// Where each object's pixels come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MaskSource {
    /// The split's `mask_visib/` PNGs (ground truth).
    Visib,
    /// The visible boxes (`bbox_visib`) of `scene_gt_info.json`: every valid depth inside.
    Box,
}

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// A weights folder (card.json + safetensors; see `pam-infer import-densefusion`).
    #[arg(long)]
    weights: PathBuf,
    /// A BOP split folder (e.g. DATASET/test) with scene_camera.json and scene_gt.json.
    #[arg(long)]
    dataset: PathBuf,
    /// The results CSV to write.
    #[arg(long)]
    out: PathBuf,
    /// Where the objects' pixels come from.
    #[arg(long, value_enum, default_value_t = MaskSource::Visib)]
    masks: MaskSource,
    /// Only this scene.
    #[arg(long)]
    scene: Option<u32>,
    /// Stop after this many images.
    #[arg(long)]
    max_images: Option<usize>,
    /// Refinement iterations (default: the card's).
    #[arg(long)]
    iterations: Option<usize>,
    /// Seed of the point subsampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Backend: flex (default), ndarray or wgpu, where compiled in.
    #[arg(long)]
    backend: Option<String>,
    /// Keep the estimates already in --out and skip their images.
    #[arg(long)]
    resume: bool,
    /// Rewrite the CSV after this many images.
    #[arg(long, default_value_t = 50)]
    flush_every: usize,
}

pub fn run(args: RunArgs) -> Result<()> {
    let device = pam_infer::backend::device(args.backend.as_deref())?;
    let estimator = PoseEstimator::load(&args.weights, device)?.with_options(EstimatorOptions {
        refine_iterations: args.iterations,
        seed: args.seed,
    });
    let split = BopSplit::open(&args.dataset)?;
    let mut estimates: Vec<PoseEstimate> = if args.resume && args.out.is_file() {
        read_results(&args.out)?
    } else {
        Vec::new()
    };
    let done: BTreeSet<(u32, u32)> = estimates.iter().map(|e| (e.scene_id, e.im_id)).collect();
    let mut images = Vec::new();
    for scene_id in split.scene_ids()? {
        if args.scene.is_some_and(|s| s != scene_id) {
            continue;
        }
        let scene = split.scene(scene_id)?;
        for im_id in scene.image_ids() {
            if !done.contains(&(scene_id, im_id)) {
                images.push((scene_id, im_id));
            }
        }
    }
    if let Some(max) = args.max_images {
        images.truncate(max);
    }
    let known: BTreeSet<u32> = estimator
        .weights
        .card
        .objects
        .iter()
        .map(|o| o.obj_id)
        .collect();
    let bar = ProgressBar::new(images.len() as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} images, {per_sec}, eta {eta} {msg}")
            .expect("valid template"),
    );
    let (mut estimated, mut failed, mut skipped) = (0usize, 0usize, 0usize);
    let mut current_scene = None;
    for (count, &(scene_id, im_id)) in images.iter().enumerate() {
        if current_scene
            .as_ref()
            .is_none_or(|s: &scenes::bop::BopScene| s.scene_id() != scene_id)
        {
            current_scene = Some(split.scene(scene_id)?);
        }
        let scene = current_scene.as_ref().expect("scene opened above");
        let frame = RgbdFrame::load_bop(scene, im_id)?;
        let mut requests = Vec::new();
        for (gt_id, gt) in scene.gt(im_id).iter().enumerate() {
            if !known.contains(&gt.obj_id) {
                skipped += 1;
                continue;
            }
            let hint = match args.masks {
                MaskSource::Visib => ObjectHint::Mask(scene.load_mask_visib(im_id, gt_id)?),
                MaskSource::Box => {
                    let info = scene.gt_info(im_id).and_then(|i| i.get(gt_id)).ok_or_else(|| {
                        InferError::Invalid(format!(
                            "scene {scene_id} image {im_id}: --masks box needs scene_gt_info.json"
                        ))
                    })?;
                    match PixelBox::from_bop_bbox(info.bbox_visib, frame.width(), frame.height()) {
                        Some(b) => ObjectHint::Box(b),
                        None => {
                            ObjectHint::Mask(image::GrayImage::new(frame.width(), frame.height()))
                        }
                    }
                }
            };
            requests.push(ObjectRequest {
                obj_id: gt.obj_id,
                hint: Some(hint),
            });
        }
        for outcome in estimator.estimate(&frame, &requests) {
            match outcome.result {
                Ok(e) => {
                    estimated += 1;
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
                    failed += 1;
                    tracing::debug!(scene_id, im_id, obj_id = outcome.obj_id, %reason, "not estimated");
                }
            }
        }
        bar.inc(1);
        if (count + 1) % args.flush_every.max(1) == 0 {
            write_results(&args.out, &estimates)?;
        }
    }
    write_results(&args.out, &estimates)?;
    bar.finish_and_clear();
    eprintln!(
        "{} images: {estimated} objects estimated, {failed} not estimated (run with \
         RUST_LOG=debug for the reasons), {skipped} annotated objects not in the weights; \
         results in {}",
        images.len(),
        args.out.display()
    );
    Ok(())
}
