//! `pam-train pose`: trains the estimator (and the refiner) on a BOP split, a real dataset in
//! its own layout (YCB-Video, Linemod_preprocessed) or frames rendered while training,
//! validating after every epoch, into a run folder whose `best/` is a pam-infer weights folder.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use pam_infer::model::{PamConfig, PamPaths};
use pam_render::models::{RunModels, load_run_models};
use pam_train::data::seeds::derive_seed;
use pam_train::data::{
    BopSource, FrameSource, LinemodFrames, LinemodSource, Loader, LoaderOptions, ObjectTable,
    OnlineOptions, OnlineRenderSource, Pastes, YcbvFrames, YcbvSource,
};
use pam_train::pose::{PRESETS, PoseRunData, PoseTrainingConfig, run_pose_training};
use pam_train::{Result, TrainError};
use scenes::Catalogue;
use scenes::catalogue::CatalogueOptions;
use scenes::preset::Preset;
use scenes::real::{MaskSource, PoseFrame, YcbVideo};

/// What a data path holds.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataFormat {
    /// A BOP split folder (e.g. DATASET/train_pbr) holding scene folders.
    Bop,
    /// A YCB-Video root in its own layout (data/, data_syn/, image_sets/, models/).
    Ycbv,
    /// DenseFusion's Linemod_preprocessed root (data/NN/, segnet_results/).
    Linemod,
    /// No files: frames rendered while training, from --render-preset.
    Online,
}

impl DataFormat {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DataFormat::Bop => "bop",
            DataFormat::Ycbv => "ycbv",
            DataFormat::Linemod => "linemod",
            DataFormat::Online => "online",
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct PoseArgs {
    /// What --data holds: bop, ycbv, linemod, or online (no --data: frames are rendered
    /// while training).
    #[arg(long, value_enum, default_value_t = DataFormat::Bop)]
    pub format: DataFormat,
    /// The training data in --format: a BOP split folder, a YCB-Video root or a
    /// Linemod_preprocessed root.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// The validation data, scored after every epoch, in --val-format. Without it, a run
    /// with --format online validates on --val-frames online frames of another seed.
    #[arg(long)]
    pub val: Option<PathBuf>,
    /// What --val holds. Default: bop when training online, otherwise --format.
    #[arg(long, value_enum)]
    pub val_format: Option<DataFormat>,
    /// ycbv: the training frames' image set (image_sets/NAME.txt); linemod: the list of each
    /// object folder (data/NN/NAME.txt); `all` for every frame.
    #[arg(long, default_value = "train")]
    pub train_list: String,
    /// The validation frames, as --train-list. Default: keyframe (ycbv), test (linemod).
    #[arg(long)]
    pub val_list: Option<String>,
    /// linemod: validate with SegNet's masks (segnet_results/) instead of the ground truth,
    /// as DenseFusion's evaluation does.
    #[arg(long)]
    pub val_segnet: bool,
    /// online: frames of the training set, each rendered when it is sampled (indexing them
    /// composes every scene once at the start: frames / views_per_scene compositions).
    #[arg(long, default_value_t = 10_000)]
    pub frames: usize,
    /// online: frames of the online validation set.
    #[arg(long, default_value_t = 200)]
    pub val_frames: usize,
    /// online: the scene preset, builtin, ycbv, lm or a TOML file; sets other than the
    /// built-in objects need their models with --models.
    #[arg(long, default_value = "builtin")]
    pub render_preset: String,
    /// online: image size relative to the preset's camera (0.5: 320x240 for 640x480).
    #[arg(long, default_value_t = 1.0)]
    pub render_scale: f64,
    /// online: the render seed. Default: the training config's seed.
    #[arg(long)]
    pub render_seed: Option<u64>,
    /// The run folder (config.json, metrics.jsonl, checkpoints/, best/, last/).
    #[arg(long)]
    pub out: PathBuf,
    /// The models folder (models_info.json + obj_XXXXXX.ply, mm, or YCB <name>/textured.obj
    /// folders). Default: bop, the models/ folder beside the training split (pam-render
    /// writes one); ycbv, the root's models/. Required for linemod (the BOP lm models); for
    /// online, the preset's models.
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
    /// Train once per seed, side by side (one process each, the threads shared out), into
    /// OUT/seed-S/, then copy the best/ weights of the seed that validates best to OUT/best/.
    #[arg(long, value_delimiter = ',', conflicts_with = "seed")]
    pub seeds: Vec<u64>,
    /// Override the config's samples per forward pass (grouped by crop size).
    #[arg(long)]
    pub batch_size: Option<usize>,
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
    /// Backend: flex (default), ndarray, or wgpu / wgpu:N (N-th discrete GPU) / wgpu:cpu
    /// (a CPU Vulkan driver), where compiled in.
    #[arg(long)]
    pub device: Option<String>,
    /// Data-parallel training on several devices, comma-separated (wgpu:0,wgpu:1): each takes
    /// its own batch of a step, the gradients are summed on the first, which steps the
    /// optimiser. The result is one device's for the same samples up to float rounding.
    #[arg(long, conflicts_with = "device")]
    pub devices: Option<String>,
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

/// The catalogue trained on, and what the sources need to be opened.
enum Models {
    /// Model files: --models or the folder the format implies.
    Files { catalogue: Catalogue, dir: PathBuf },
    /// The render preset's models (its catalogue of targets, and the distractors).
    Online {
        preset: Box<Preset>,
        models: Box<RunModels>,
    },
}

impl Models {
    fn catalogue(&self) -> &Catalogue {
        match self {
            Models::Files { catalogue, .. } => catalogue,
            Models::Online { models, .. } => &models.targets,
        }
    }
}

/// `--data`, which every format but online needs.
fn data_path(args: &PoseArgs) -> Result<&Path> {
    args.data.as_deref().ok_or_else(|| {
        TrainError::Invalid(format!(
            "--data: required with --format {} (only --format online trains without files)",
            args.format.name()
        ))
    })
}

/// The models of --format: BOP models beside the split or --models, the YCB-Video root's
/// models/ or --models, --models for linemod, the render preset's for online.
fn open_models(args: &PoseArgs) -> Result<Models> {
    let files = |dir: &Path| -> Result<Models> {
        let (catalogue, dir) = load_models(dir, Some(dir))?;
        Ok(Models::Files { catalogue, dir })
    };
    match args.format {
        DataFormat::Bop => {
            let (catalogue, dir) = load_models(data_path(args)?, args.models.as_deref())?;
            Ok(Models::Files { catalogue, dir })
        }
        DataFormat::Ycbv => match &args.models {
            Some(dir) => files(dir),
            None => files(&data_path(args)?.join("models")),
        },
        DataFormat::Linemod => match &args.models {
            Some(dir) => files(dir),
            None => Err(TrainError::Invalid(
                "--format linemod: pass --models (the BOP lm models: LineMod object numbers \
                 are their ids)"
                    .into(),
            )),
        },
        DataFormat::Online => {
            let preset = Preset::resolve(&args.render_preset)?;
            let models = load_run_models(&preset, args.models.as_deref())?;
            Ok(Models::Online {
                preset: Box::new(preset),
                models: Box::new(models),
            })
        }
    }
}

/// The training and validation sources, and the inputs the run records.
struct Sources {
    train: Arc<dyn FrameSource>,
    val: Arc<dyn FrameSource>,
    inputs: Vec<String>,
}

/// Tag of the online validation set's seed, apart from the training set's.
const ONLINE_VAL_TAG: u64 = 0x5641_4c53; // "VALS"

/// A dataset on disk in one of the file formats (not online).
pub struct FileSource<'a> {
    pub format: DataFormat,
    pub path: &'a Path,
    /// The frame list: YCB-Video's image_sets name or Linemod's train/test.
    pub list: &'a str,
    /// Linemod objects to read (YCB-Video and BOP frames carry their own).
    pub objects: &'a [u32],
    /// Linemod's masks: ground truth or SegNet's.
    pub mask: MaskSource,
}

/// Opens a dataset on disk. YCB-Video's poses are moved into the catalogue meshes' frame;
/// the offsets are found once and kept in `ycbv_frame` for the next YCB-Video source.
pub fn open_file_source(
    s: &FileSource,
    catalogue: &Catalogue,
    ycbv_frame: &mut Option<PoseFrame>,
) -> Result<Arc<dyn FrameSource>> {
    Ok(match s.format {
        DataFormat::Bop => Arc::new(BopSource::open(s.path)?),
        DataFormat::Ycbv => {
            let dataset = YcbVideo::open(s.path)?;
            let frame = match ycbv_frame {
                Some(f) => f.clone(),
                None => {
                    eprintln!(
                        "aligning YCB-Video's points.xyz with the {} catalogue meshes",
                        catalogue.len()
                    );
                    let f = PoseFrame::Mesh(YcbvSource::mesh_offsets(&dataset, catalogue)?);
                    *ycbv_frame = Some(f.clone());
                    f
                }
            };
            Arc::new(YcbvSource::new(
                dataset.with_pose_frame(frame),
                &YcbvFrames::parse(s.list),
            )?)
        }
        DataFormat::Linemod => Arc::new(LinemodSource::open(
            s.path,
            s.objects,
            &LinemodFrames::parse(s.list),
            s.mask,
        )?),
        DataFormat::Online => {
            return Err(TrainError::Invalid(
                "--format online: frames rendered while training have no files to open".into(),
            ));
        }
    })
}

fn open_sources(
    args: &PoseArgs,
    models: Models,
    catalogue: &Catalogue,
    seed: u64,
) -> Result<Sources> {
    let val_format = match (args.val_format, args.format, &args.val) {
        (Some(f), _, _) => f,
        (None, DataFormat::Online, Some(_)) => DataFormat::Bop,
        (None, f, _) => f,
    };
    // YCB-Video's offsets are computed once for both splits.
    let mut ycbv_frame: Option<PoseFrame> = None;
    let mut open_files = |format: DataFormat, path: &Path, list: &str, val: bool| {
        let mask = if val && args.val_segnet {
            MaskSource::SegNet
        } else {
            MaskSource::GroundTruth
        };
        let opened = FileSource {
            format,
            path,
            list,
            objects: &args.objects,
            mask,
        };
        open_file_source(&opened, catalogue, &mut ycbv_frame)
    };
    let val_list = |format: DataFormat| {
        args.val_list.clone().unwrap_or_else(|| {
            match format {
                DataFormat::Ycbv => "keyframe",
                _ => "test",
            }
            .to_string()
        })
    };
    let (train, online, mut inputs) = match models {
        Models::Files { dir, .. } => {
            let data = data_path(args)?;
            let train = open_files(args.format, data, &args.train_list, false)?;
            let inputs = vec![data.display().to_string(), dir.display().to_string()];
            (train, None, inputs)
        }
        Models::Online { preset, models } => {
            let options = OnlineOptions {
                seed: args.render_seed.unwrap_or(seed),
                frames: args.frames,
                scale: args.render_scale,
                ..OnlineOptions::default()
            };
            let source = Arc::new(OnlineRenderSource::from_run_models(
                &preset, *models, options,
            )?);
            let mut inputs = vec![source.name().to_string()];
            inputs.extend(args.models.iter().map(|d| d.display().to_string()));
            (source.clone() as Arc<dyn FrameSource>, Some(source), inputs)
        }
    };
    let val: Arc<dyn FrameSource> = match (val_format, &args.val) {
        (DataFormat::Online, _) => {
            let Some(online) = &online else {
                return Err(TrainError::Invalid(
                    "--val-format online: only with --format online (the validation frames \
                     are rendered from the training preset)"
                        .into(),
                ));
            };
            let val_seed = derive_seed(online.options().seed, &[ONLINE_VAL_TAG]);
            Arc::new(online.reseeded(val_seed, args.val_frames))
        }
        (format, Some(path)) => open_files(format, path, &val_list(format), true)?,
        (format, None) => {
            return Err(TrainError::Invalid(format!(
                "--val: required with --val-format {} (only online validation needs no files)",
                format.name()
            )));
        }
    };
    inputs.insert(1, val.name().to_string());
    Ok(Sources { train, val, inputs })
}

fn config_for(args: &PoseArgs, num_objects: usize) -> Result<PoseTrainingConfig> {
    let mut config = match &args.config {
        Some(path) => scenes::io::read_json_upgraded(path, PoseTrainingConfig::upgrade_json)?,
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
    if let Some(b) = args.batch_size {
        config.batch_size = b;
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

/// Reads the models, the config and the frame sources named by `args`.
pub fn prepare(args: &PoseArgs) -> Result<Prepared> {
    let models = open_models(args)?;
    let catalogue = models.catalogue().clone();
    let objects: Vec<u32> = if args.objects.is_empty() {
        catalogue.ids()
    } else {
        args.objects.clone()
    };
    let config = if args.resume {
        let (_, mut saved): (_, PoseTrainingConfig) =
            pam_train::run_dir::RunDir::open_upgraded(&args.out, PoseTrainingConfig::upgrade_json)?;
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
    let sources = open_sources(args, models, &catalogue, config.seed)?;
    let (train_source, val_source) = (sources.train, sources.val);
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
            train_source.name()
        )));
    }
    Ok(Prepared {
        config,
        catalogue,
        table,
        train,
        val,
        inputs: sources.inputs,
    })
}

/// One run (`--seeds` runs go through `pose_seeds`, which starts one of these per seed).
pub fn run(args: PoseArgs) -> Result<()> {
    // Bad device names fail before the data is indexed.
    let devices: Vec<_> = match &args.devices {
        Some(list) => pam_infer::backend::devices(list)?,
        None => vec![pam_infer::backend::device(args.device.as_deref())?],
    }
    .into_iter()
    .map(|d| d.autodiff())
    .collect();
    let p = prepare(&args)?;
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
        devices,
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
