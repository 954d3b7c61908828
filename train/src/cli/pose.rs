//! `pam-train pose`: trains the estimator (and the refiner) on a BOP split, validating on
//! another, into a run folder whose `best/` is a pam-infer weights folder.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use pam_infer::model::{PamConfig, PamPaths};
use pam_train::data::{BopSource, FrameSource, Loader, LoaderOptions, ObjectTable, Pastes};
use pam_train::pose::{PRESETS, PoseRunData, PoseTrainingConfig, run_pose_training};
use pam_train::{Result, TrainError};
use scenes::Catalogue;
use scenes::catalogue::CatalogueOptions;

#[derive(clap::Args, Debug)]
pub struct PoseArgs {
    /// The training split: a BOP split folder (e.g. DATASET/train_pbr) holding scene folders.
    #[arg(long)]
    pub data: PathBuf,
    /// The validation split (BOP), scored after every epoch.
    #[arg(long)]
    pub val: PathBuf,
    /// The run folder (config.json, metrics.jsonl, checkpoints/, best/, last/).
    #[arg(long)]
    pub out: PathBuf,
    /// The models folder (models_info.json + obj_XXXXXX.ply, mm). Default: the models/
    /// folder beside the training split (pam-render writes one).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// The objects to train, BOP ids, in class order. Default: every object of the models.
    #[arg(long, value_delimiter = ',')]
    pub objects: Vec<u32>,
    /// linemod, ycb or quick (the CPU-sized network).
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// A training config JSON (see `pam-train presets`) instead of the preset.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override the config's epochs.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Override the config's cap on training samples per epoch.
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Override the config's cap on validation samples.
    #[arg(long)]
    pub max_val: Option<usize>,
    /// Override the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// No attention modules (the paper's base network).
    #[arg(long)]
    pub no_pam: bool,
    /// PAM reduction ratio r.
    #[arg(long)]
    pub reduction: Option<usize>,
    /// PAM paths: both, channel_only, geometric_only or none.
    #[arg(long, value_parser = parse_paths)]
    pub paths: Option<PamPaths>,
    /// Continue the run in --out from its last checkpoint (its own config is used).
    #[arg(long)]
    pub resume: bool,
    /// Backend: flex (default), ndarray or wgpu, where compiled in.
    #[arg(long)]
    pub device: Option<String>,
    /// Threads that prepare samples (0: on the training thread).
    #[arg(long, default_value_t = 1)]
    pub workers: usize,
}

fn parse_paths(s: &str) -> std::result::Result<PamPaths, String> {
    serde_json::from_value(serde_json::Value::String(s.into()))
        .map_err(|_| format!("{s:?}: expected both, channel_only, geometric_only or none"))
}

/// The catalogue of `--models`, else of the models/ folder beside the split.
pub fn load_models(split: &Path, models: Option<&Path>) -> Result<(Catalogue, PathBuf)> {
    let dir = match models {
        Some(d) => d.to_path_buf(),
        None => {
            let beside = split.join("..").join("models");
            if !beside.is_dir() {
                return Err(TrainError::Invalid(format!(
                    "{}: no models/ folder beside the split; pass --models",
                    split.display()
                )));
            }
            beside
        }
    };
    let options = CatalogueOptions {
        mesh: scenes::LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
        ..Default::default()
    };
    Ok((Catalogue::load(&dir, &options)?, dir))
}

fn config_for(args: &PoseArgs, num_objects: usize) -> Result<PoseTrainingConfig> {
    let mut config = match &args.config {
        Some(path) => scenes::io::read_json(path)?,
        None => PoseTrainingConfig::preset(&args.preset, num_objects).ok_or_else(|| {
            TrainError::Invalid(format!(
                "--preset {}: expected one of {}",
                args.preset,
                PRESETS.join(", ")
            ))
        })?,
    };
    if let Some(e) = args.epochs {
        config.epochs = e;
    }
    if args.max_samples.is_some() {
        config.max_samples_per_epoch = args.max_samples;
    }
    if args.max_val.is_some() {
        config.max_val_samples = args.max_val;
    }
    if let Some(s) = args.seed {
        config.seed = s;
    }
    if args.no_pam {
        config = config.without_pam();
    }
    if args.reduction.is_some() || args.paths.is_some() {
        let pam = PamConfig {
            reduction: args.reduction.unwrap_or(config.estimator.pam.reduction),
            paths: args.paths.unwrap_or(config.estimator.pam.paths),
            ..config.estimator.pam.clone()
        };
        config.estimator.pam = pam.clone();
        config.refiner.pam = pam;
    }
    if config.estimator.num_objects != num_objects {
        return Err(TrainError::Config {
            file: args.config.clone().unwrap_or_else(|| "preset".into()),
            field: "estimator.num_objects".into(),
            message: format!(
                "{}, but {num_objects} objects are trained",
                config.estimator.num_objects
            ),
        });
    }
    Ok(config)
}

/// The loaders and objects of a run, from the command line.
pub struct Prepared {
    pub config: PoseTrainingConfig,
    pub catalogue: Catalogue,
    pub table: Arc<ObjectTable>,
    pub train: Loader,
    pub val: Loader,
    pub inputs: Vec<String>,
}

impl Prepared {
    pub fn data(&self) -> PoseRunData<'_> {
        PoseRunData {
            train: &self.train,
            val: &self.val,
            objects: &self.table,
            catalogue: &self.catalogue,
            inputs: self.inputs.clone(),
        }
    }
}

/// Reads the models, the config and the splits named by `args`.
pub fn prepare(args: &PoseArgs) -> Result<Prepared> {
    let (catalogue, models_dir) = load_models(&args.data, args.models.as_deref())?;
    let objects: Vec<u32> = if args.objects.is_empty() {
        catalogue.ids()
    } else {
        args.objects.clone()
    };
    let config = if args.resume {
        let (_, mut saved): (_, PoseTrainingConfig) = pam_train::run_dir::RunDir::open(&args.out)?;
        if let Some(e) = args.epochs {
            saved.epochs = e;
        }
        saved
    } else {
        config_for(args, objects.len())?
    };
    let table = Arc::new(ObjectTable::from_catalogue(
        &catalogue,
        &objects,
        ObjectTable::DEFAULT_POOL_SIZE,
        config.seed,
    )?);
    let train_source: Arc<dyn FrameSource> = Arc::new(BopSource::open(&args.data)?);
    let val_source: Arc<dyn FrameSource> = Arc::new(BopSource::open(&args.val)?);
    let pastes = Pastes {
        backgrounds: None,
        occluders: config
            .samples
            .augment
            .occlusion
            .is_some()
            .then(|| train_source.clone()),
    };
    let loader_options = |seed: u64, shuffle: bool| LoaderOptions {
        seed,
        shuffle,
        workers: args.workers,
        prefetch: 4,
    };
    let train = Loader::new(
        train_source.clone(),
        table.clone(),
        config.samples,
        pastes,
        loader_options(config.seed, true),
    )?;
    let val = Loader::new(
        val_source,
        table.clone(),
        config.samples.without_augmentation(),
        Pastes::none(),
        loader_options(config.seed ^ 0x7a1, true),
    )?;
    if train.is_empty() {
        return Err(TrainError::Invalid(format!(
            "{}: no training instance of the objects {objects:?}",
            args.data.display()
        )));
    }
    let inputs = vec![
        args.data.display().to_string(),
        args.val.display().to_string(),
        models_dir.display().to_string(),
    ];
    Ok(Prepared {
        config,
        catalogue,
        table,
        train,
        val,
        inputs,
    })
}

pub fn run(args: PoseArgs) -> Result<()> {
    let p = prepare(&args)?;
    let device = pam_infer::backend::device(args.device.as_deref())?.autodiff();
    eprintln!(
        "training {} objects on {} items ({} validation) with the {} config into {}",
        p.table.len(),
        p.train.len(),
        p.val.len(),
        p.config.preset,
        args.out.display()
    );
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let summary = run_pose_training(
        p.config.clone(),
        &p.data(),
        &args.out,
        args.resume,
        device,
        progress,
    )?;
    eprint!("{}", summary.table());
    match (summary.best_distance_m, summary.best_pass_rate) {
        (Some(d), Some(p)) => eprintln!(
            "best validation: {:.1} mm mean distance, {:.1}% under 0.1 x diameter; weights in {}",
            d * 1000.0,
            p * 100.0,
            summary.weights_dir.display()
        ),
        _ => eprintln!("no validation result yet"),
    }
    Ok(())
}
