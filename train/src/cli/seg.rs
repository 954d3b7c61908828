//! `pam-train seg`: trains the segmentation decoder on a BOP split's visible masks, and can add
//! the best network to a pose run's weights folder.

use crate::cli::run_args::RunArgs;
use std::path::PathBuf;

use pam_train::Result;
use pam_train::seg::{SegTrainingConfig, export_into, run_seg_training};

use super::pose::load_models;

pub const EXAMPLES: &str = "Examples:
  # the quick SegNet, added to a pose run's weights (pam-infer then segments frames itself)
  pam-train seg --data D/train_pbr --val V/train_pbr --objects 6,7,8 --out runs/demo-seg \\
                --into runs/demo/best
  # the acceptance recipe of docs/benchmarks.md: the quick preset, 20 epochs of 650 crops
  pam-train seg --data D/train_pbr --val V/test --objects 6,7,8 --out runs/seg \\
                --epochs 20 --samples-per-epoch 650
  # larger crops than the preset's 160x128, the rate falling to 0 along a half cosine
  pam-train seg --data D/train_pbr --val V/test --objects 6,7,8 --out runs/seg-wide \\
                --train-crop 224 160 --cosine-decay";

#[derive(clap::Args, Debug)]
pub struct SegArgs {
    /// The training split (BOP).
    #[arg(long)]
    pub data: PathBuf,
    /// The validation split (BOP): cross-entropy and per-class IoU after every epoch.
    #[arg(long)]
    pub val: PathBuf,
    /// The models folder (for the object list). Default: the models/ folder beside the split.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// The objects, BOP ids, in class order (label k + 1 is the k-th). Default: every object
    /// of the models. Use the pose run's list to merge into its weights.
    #[arg(long, value_delimiter = ',')]
    pub objects: Vec<u32>,
    /// densefusion or quick.
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// A segmentation training config JSON instead of the preset.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Training images per epoch (overrides the preset's).
    #[arg(long)]
    pub samples_per_epoch: Option<usize>,
    /// Adam's learning rate (overrides the preset's).
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Weight the classes by median frequency balancing instead of every pixel alike.
    #[arg(long)]
    pub balance_classes: bool,
    /// Train on crops of WIDTH x HEIGHT pixels (multiples of 32) of the resized frames, at
    /// seeded random positions (overrides the preset's `train_crop`); validation sees whole
    /// frames.
    #[arg(long, num_args = 2, value_names = ["WIDTH", "HEIGHT"])]
    pub train_crop: Option<Vec<u32>>,
    /// Let the learning rate fall along a half cosine to 0 at the run's last step (overrides
    /// the preset's constant rate).
    #[arg(long)]
    pub cosine_decay: bool,
    /// Add the best network to this pam-infer weights folder (its card gets the decoder).
    #[arg(long)]
    pub into: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunArgs,
}

pub fn run(args: SegArgs) -> Result<()> {
    let (catalogue, _) = load_models(&args.data, args.models.as_deref())?;
    let objects: Vec<u32> = if args.objects.is_empty() {
        catalogue.ids()
    } else {
        args.objects.clone()
    };
    let mut config = match &args.config {
        Some(path) => scenes::io::read_json_upgraded(path, SegTrainingConfig::upgrade_json)?,
        None => SegTrainingConfig::preset(&args.preset, objects.len())?,
    };
    if let Some(e) = args.run.epochs {
        config.epochs = e;
    }
    if let Some(s) = args.run.seed {
        config.seed = s;
    }
    if let Some(n) = args.samples_per_epoch {
        config.samples_per_epoch = Some(n);
    }
    if let Some(lr) = args.learning_rate {
        config.learning_rate = lr;
    }
    if args.balance_classes {
        config.balance_classes = true;
    }
    if args.cosine_decay {
        config.cosine_decay = true;
    }
    if let Some(crop) = &args.train_crop {
        config.train_crop = Some([crop[0], crop[1]]);
    }
    let device = pam_infer::backend::device(args.run.device.as_deref())?.autodiff();
    let summary = run_seg_training(
        &config,
        &args.data,
        &args.val,
        &objects,
        &args.run.out,
        args.run.resume,
        &device,
    )?;
    if let Some(weights) = &args.into {
        export_into(&summary.best_dir, weights)?;
        eprintln!(
            "added the segmentation network to {} (pam-infer now segments frames without masks)",
            weights.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::SegArgs;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        seg: SegArgs,
    }

    fn parse(extra: &[&str]) -> Result<SegArgs, clap::Error> {
        let base = ["pam-train", "--data", "d", "--val", "v", "--out", "o"];
        Cli::try_parse_from(base.iter().chain(extra)).map(|cli| cli.seg)
    }

    /// `--train-crop` takes the width and the height as two values, as the examples write it.
    #[test]
    fn train_crop_takes_width_then_height() {
        let args = parse(&["--train-crop", "224", "160", "--cosine-decay"]).unwrap();
        assert_eq!(args.train_crop, Some(vec![224, 160]));
        assert!(args.cosine_decay);
        assert!(parse(&["--train-crop", "224"]).is_err());
        assert_eq!(parse(&[]).unwrap().train_crop, None);
    }
}
