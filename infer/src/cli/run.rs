//! `pam-infer run`: estimates the poses of every annotated object of a BOP split and writes a
//! BOP results CSV. Masks come from the split's ground-truth visible masks (`mask_visib/`, an
//! oracle segmentation, as pose-only benchmarks use), from the boxes in `scene_gt_info.json`,
//! or from the weights' segmentation network (`--masks segment`: one estimate per predicted
//! instance region, largest first, no ground truth read).
//! The CSV is rewritten atomically every `--flush-every` images, and `--resume` skips the
//! images it already holds.

use std::path::PathBuf;

use pam_infer::Result;
use pam_infer::batch::{MaskSource, SplitRun, run_split, split_images};
use pam_infer::pipeline::{EstimatorOptions, PoseEstimator};
use scenes::bop::{BopSplit, PoseEstimate, read_results, write_results};

/// `--masks`, as [`MaskSource`].
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum MaskArg {
    /// The split's `mask_visib/` PNGs (ground truth).
    Visib,
    /// The visible boxes (`bbox_visib`) of `scene_gt_info.json`: every valid depth inside.
    Box,
    /// The weights' segmentation network: one estimate per predicted instance region
    /// (4-connected pieces of a class, cut at depth jumps, regions below 50 pixels dropped).
    Segment,
}

impl From<MaskArg> for MaskSource {
    fn from(m: MaskArg) -> Self {
        match m {
            MaskArg::Visib => MaskSource::Visib,
            MaskArg::Box => MaskSource::Box,
            MaskArg::Segment => MaskSource::Segment,
        }
    }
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
    #[arg(long, value_enum, default_value_t = MaskArg::Visib)]
    masks: MaskArg,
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
    /// Backend: flex (default), ndarray, or wgpu / wgpu:N (N-th discrete GPU) / wgpu:cpu
    /// (a CPU Vulkan driver), where compiled in.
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
    let run = SplitRun {
        masks: args.masks.into(),
        scene: args.scene,
        max_images: args.max_images,
        done: estimates.iter().map(|e| (e.scene_id, e.im_id)).collect(),
        progress: true,
    };
    let images = split_images(&split, &run)?;
    let counts = run_split(
        &estimator,
        &split,
        &images,
        &run,
        &mut estimates,
        args.flush_every,
        |all| Ok(write_results(&args.out, all)?),
    )?;
    eprintln!(
        "{} images: {} objects estimated, {} not estimated (run with RUST_LOG=debug for the \
         reasons), {} annotated objects not in the weights; results in {}",
        counts.images,
        counts.estimated,
        counts.not_estimated,
        counts.unknown_objects,
        args.out.display()
    );
    Ok(())
}
