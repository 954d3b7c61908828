//! `pam-infer seg-eval`: segments every image of a BOP split with a weights folder's SegNet and
//! scores the label maps against the ground truth of the split's visible masks: per-class IoU,
//! the mean over the object classes (background excluded), pixel accuracy, and the share of
//! instances found.

use std::path::PathBuf;

use pam_infer::seg_eval::{SegEvalOptions, evaluate_segmentation};
use pam_infer::segmentation::InstanceOptions;
use pam_infer::weights::Weights;
use pam_infer::weights::native::SEGMENTATION_FILE;
use pam_infer::{InferError, Result};
use scenes::bop::BopSplit;

pub const EXAMPLES: &str = "\
Examples:
  # score the SegNet of a weights folder on the first 50 images of LineMod's test split
  pam-infer seg-eval --weights weights/df-lm --split data/lm/test --max-images 50 --out seg-lm.md

  # one scene, the figures also as JSON
  pam-infer seg-eval --weights weights/quick --split data/quick/test --scene 3 --json seg.json";

#[derive(clap::Args, Debug)]
pub struct SegEvalArgs {
    /// A weights folder whose card names a segmentation network (segmentation.safetensors);
    /// the card's object list maps each class to its BOP object id.
    #[arg(long)]
    weights: PathBuf,
    /// A BOP split folder (e.g. DATASET/test) with scene_gt.json, scene_camera.json, rgb/ and
    /// mask_visib/ in each scene folder (depth/ is used for the instance split when present).
    #[arg(long)]
    split: PathBuf,
    /// Only this scene.
    #[arg(long)]
    scene: Option<u32>,
    /// Stop after this many images.
    #[arg(long)]
    max_images: Option<usize>,
    /// Write the Markdown report here (atomically) instead of printing it.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write every figure as JSON here (atomically).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Predicted instance regions with fewer pixels are dropped.
    #[arg(long, default_value_t = InstanceOptions::default().min_pixels)]
    min_pixels: usize,
    /// Neighbouring pixels whose depths differ by more than this (mm) belong to different
    /// instances.
    #[arg(long, default_value_t = InstanceOptions::default().max_depth_step_mm)]
    depth_step_mm: f32,
    /// Backend: flex (default), ndarray, or wgpu / wgpu:N / wgpu:cpu, where compiled in.
    #[arg(long)]
    backend: Option<String>,
}

pub fn run(args: SegEvalArgs) -> Result<()> {
    let device = pam_infer::backend::device(args.backend.as_deref())?;
    let weights = Weights::load(&args.weights, &device)?;
    let net = weights.segmentation.as_ref().ok_or_else(|| {
        InferError::Invalid(format!(
            "{}: the card names no segmentation network (expected a \"segmentation\" entry \
             and {SEGMENTATION_FILE}; `pam-train seg --into` adds one)",
            args.weights.join("card.json").display()
        ))
    })?;
    let split = BopSplit::open(&args.split)?;
    let options = SegEvalOptions {
        scene: args.scene,
        max_images: args.max_images,
        instances: InstanceOptions {
            min_pixels: args.min_pixels,
            max_depth_step_mm: args.depth_step_mm,
        },
        progress: true,
    };
    let report = evaluate_segmentation(
        net,
        weights.segmentation_scale(),
        &device,
        &weights.card.objects,
        &split,
        &options,
    )?;
    let text = report.to_markdown();
    match &args.out {
        Some(path) => {
            scenes::io::write_atomic(path, text.as_bytes())?;
            tracing::info!("wrote {}", path.display());
        }
        None => print!("{text}"),
    }
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&report.to_json())
            .map_err(|e| InferError::Invalid(format!("cannot serialise the report: {e}")))?
            + "\n";
        scenes::io::write_atomic(path, json.as_bytes())?;
        tracing::info!("wrote {}", path.display());
    }
    Ok(())
}
