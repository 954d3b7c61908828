//! `pam-train classify` (train PointNet / DGCNN, with or without PAMs, on a point-cloud
//! classification set) and `pam-train classify-bench` (their milliseconds per batch).

use crate::cli::run_args::RunArgs;
use std::path::PathBuf;

use scenes::clouds::ClassCloudSet;

use pam_train::classify::{
    ClassSamples, ClassifierKind, ClassifyBenchConfig, ClassifyTrainingConfig, CloudSetSplit,
    InMemoryClouds, SyntheticShapes, run_classify_bench, run_classify_training,
};
use pam_train::run_dir::CONFIG_FILE;
use pam_train::{Result, TrainError};

const CLASSIFY_EXAMPLES: &str = "\
Examples:
  # PointNet + PAM, the paper's schedule (250 epochs); the same command with --resume continues it
  pam-train classify --data ModelNet40 --model pointnet --pam --out runs/pointnet-pam

  # DGCNN without PAM, shortened for a 2-core CPU (12 epochs), on 512 points per cloud
  pam-train classify --data modelnet40_normal_resampled --model dgcnn --preset quick \\
            --points 512 --out runs/dgcnn-quick

  # continue it up to 20 epochs after an interruption (the config comes from the run folder)
  pam-train classify --data modelnet40_normal_resampled --out runs/dgcnn-quick --resume --epochs 20

  # rendered YCB-Video views in the models' axes with their sizes kept
  # (pam-render clouds --frame object --scale-mm 100); the YCB models stand on z
  pam-train classify --data datasets/ycbv_aligned --model pointnet --pam --preset quick \\
            --keep-scale --up-axis 2 --out runs/ycbv-pointnet-pam

  # no data set: spheres, cubes and cylinders, to try the pipeline in a minute
  pam-train classify --synthetic 32 --model pointnet --preset quick --points 256 --out runs/try

  # print a preset's config, edit it, and train with it
  pam-train classify --data ModelNet40 --model dgcnn --pam --print-config --out x > dgcnn.json
  pam-train classify --data ModelNet40 --config dgcnn.json --out runs/dgcnn-edited";

#[derive(clap::Args, Debug)]
#[command(after_help = CLASSIFY_EXAMPLES)]
pub struct ClassifyArgs {
    /// The set: ModelNet40's OFF tree (`ROOT/<class>/{train,test}/*.off`) or
    /// `modelnet40_normal_resampled`.
    #[arg(long, conflicts_with = "synthetic")]
    pub data: Option<PathBuf>,
    /// No data set: spheres, cubes and cylinders, this many training clouds of each (a quarter
    /// as many test clouds), to try the pipeline.
    #[arg(long)]
    pub synthetic: Option<usize>,
    /// pointnet or dgcnn (default on --resume: the run's own config).
    #[arg(long)]
    pub model: Option<String>,
    /// Put PAMs at the paper's sites (PointNet: after the 64-, 128- and 1024-d shared MLP outputs;
    /// DGCNN: after each EdgeConv).
    #[arg(long)]
    pub pam: bool,
    /// original (the paper's schedule, 250 epochs) or quick (12 epochs, for a CPU).
    #[arg(long, default_value = "original")]
    pub preset: String,
    /// A classification training config JSON instead of --model / --preset.
    #[arg(long, conflicts_with_all = ["model", "preset", "pam"])]
    pub config: Option<PathBuf>,
    /// Override the config's batch size.
    #[arg(long)]
    pub batch: Option<usize>,
    /// Override the config's points per cloud.
    #[arg(long)]
    pub points: Option<usize>,
    /// Use the files' coordinates as they are instead of moving each cloud to the unit sphere
    /// (sets written by `pam-render clouds --scale-mm`).
    #[arg(long)]
    pub keep_scale: bool,
    /// The axis PointNet's rotation augmentation turns about: 0 = x, 1 = y (ModelNet40),
    /// 2 = z (the YCB and BOP models).
    #[arg(long)]
    pub up_axis: Option<usize>,
    /// Print the config that would run, as JSON, and stop.
    #[arg(long)]
    pub print_config: bool,
    #[command(flatten)]
    pub run: RunArgs,
}

/// The training and test clouds of the arguments' data.
fn open_data(
    args: &ClassifyArgs,
    points: usize,
    seed: u64,
    normalize: bool,
) -> Result<(InMemoryClouds, InMemoryClouds)> {
    if let Some(per_class) = args.synthetic {
        let train = SyntheticShapes {
            per_class,
            points,
            seed,
        };
        let test = SyntheticShapes {
            per_class: (per_class / 4).max(1),
            points,
            seed: seed.wrapping_add(1),
        };
        return Ok((train.build(), test.build()));
    }
    let dir = data_dir(args)?;
    let (train, test) = CloudSetSplit::open_train_test(dir, points, seed, normalize)?;
    eprintln!(
        "reading {} clouds of {}",
        train.len() + test.len(),
        dir.display()
    );
    Ok((
        InMemoryClouds::collect(&train)?,
        InMemoryClouds::collect(&test)?,
    ))
}

fn data_dir(args: &ClassifyArgs) -> Result<&std::path::Path> {
    args.data.as_deref().ok_or_else(|| {
        TrainError::Invalid("no data: pass --data DIR (ModelNet40) or --synthetic N".into())
    })
}

/// The class count of the arguments' data (its class list, no clouds read).
fn class_count(args: &ClassifyArgs) -> Result<usize> {
    if args.synthetic.is_some() {
        return Ok(pam_train::classify::synthetic::SHAPES.len());
    }
    Ok(ClassCloudSet::open(data_dir(args)?)?.class_count())
}

pub fn run(args: ClassifyArgs) -> Result<()> {
    let mut config = match (&args.config, &args.model) {
        (Some(path), _) => scenes::io::read_json(path)?,
        (None, Some(model)) => ClassifyTrainingConfig::preset(
            ClassifierKind::parse(model)?,
            &args.preset,
            args.pam,
            class_count(&args)?,
        )?,
        (None, None) if args.run.resume => scenes::io::read_json(&args.run.out.join(CONFIG_FILE))?,
        (None, None) => {
            return Err(TrainError::Invalid(
                "pass --model pointnet|dgcnn (or --config FILE, or --resume a run)".into(),
            ));
        }
    };
    if let Some(e) = args.run.epochs {
        config.epochs = e;
    }
    if let Some(b) = args.batch {
        config.batch_size = b;
    }
    if let Some(p) = args.points {
        config.points = p;
    }
    if let Some(s) = args.run.seed {
        config.seed = s;
    }
    if args.keep_scale {
        config.normalize = false;
    }
    if let Some(axis) = args.up_axis {
        config.augment.up_axis = axis;
    }
    if args.print_config {
        println!(
            "{}",
            serde_json::to_string_pretty(&config).expect("configs serialise")
        );
        return Ok(());
    }
    let (train, test) = open_data(&args, config.points, config.seed, config.normalize)?;
    eprintln!(
        "{} training and {} test clouds of {} classes, {} points each",
        train.len(),
        test.len(),
        train.class_count(),
        config.points
    );
    let device = pam_infer::backend::device(args.run.device.as_deref())?.autodiff();
    run_classify_training(
        &config,
        &train,
        &test,
        &args.run.out,
        args.run.resume,
        &device,
    )?;
    Ok(())
}

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Example:\n  RAYON_NUM_THREADS=2 pam-train classify-bench --json > classify-bench.json"
)]
pub struct ClassifyBenchArgs {
    /// Clouds per batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Points per cloud.
    #[arg(long, default_value_t = 1024)]
    pub points: usize,
    /// Timed runs per number (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Untimed runs first.
    #[arg(long, default_value_t = 1)]
    pub warmup: usize,
    /// DGCNN's neighbours (default 20).
    #[arg(long)]
    pub k: Option<usize>,
    /// Backend: flex (default), ndarray, or wgpu / wgpu:N (N-th discrete GPU) / wgpu:cpu
    /// (a CPU Vulkan driver), where compiled in.
    #[arg(long)]
    pub device: Option<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn bench(args: ClassifyBenchArgs) -> Result<()> {
    let device = match args.device.as_deref() {
        Some(name) => Some(pam_infer::backend::device(Some(name))?),
        None => None,
    };
    let report = run_classify_bench(&ClassifyBenchConfig {
        batch: args.batch,
        points: args.points,
        repeats: args.repeats,
        warmup: args.warmup,
        dgcnn_k: args.k,
        device,
        ..ClassifyBenchConfig::default()
    })?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).expect("report serialises")
        );
    } else {
        print!("{}", report.to_table());
    }
    Ok(())
}
