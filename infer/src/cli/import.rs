//! `pam-infer import-densefusion`: DenseFusion's PyTorch checkpoints -> a native weights folder.

use std::path::PathBuf;

use pam_infer::Result;
use pam_infer::weights::densefusion::import;

#[derive(clap::Args, Debug)]
pub struct ImportArgs {
    /// The estimator checkpoint (`pose_model_*.pth`, zip or legacy container).
    #[arg(long)]
    pose: PathBuf,
    /// The refiner checkpoint (`pose_refine_model_*.pth`).
    #[arg(long)]
    refine: Option<PathBuf>,
    /// The benchmark the checkpoint was trained on: lm (13 objects) or ycbv (21).
    #[arg(long, value_parser = super::eval::parse_benchmark)]
    benchmark: scenes::catalogue::Dataset,
    /// The weights folder to write.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: ImportArgs) -> Result<()> {
    let device = pam_infer::backend::device(None)?;
    let weights = import(&args.pose, args.refine.as_deref(), args.benchmark, &device)?;
    weights.save(&args.out)?;
    eprintln!(
        "wrote {} ({} objects, {} points, refiner: {})",
        args.out.display(),
        weights.card.objects.len(),
        weights.card.estimator.num_points,
        if weights.refiner.is_some() {
            "yes"
        } else {
            "no"
        }
    );
    Ok(())
}
