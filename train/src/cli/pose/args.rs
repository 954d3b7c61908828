//! The command line of `pam-train pose`: [`PoseArgs`], the [`DataFormat`] of a data path, and
//! the checks on the arguments themselves.

use crate::cli::run_args::RunArgs;
use std::path::{Path, PathBuf};

use pam_infer::model::PamPaths;
use pam_train::{Result, TrainError};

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
    /// Override the config's cap on training samples per epoch.
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Override the config's cap on validation samples.
    #[arg(long)]
    pub max_val: Option<usize>,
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
    /// Data-parallel training on several devices, comma-separated (wgpu:0,wgpu:1): each takes
    /// its own batch of a step, the gradients are summed on the first, which steps the
    /// optimiser. The result is one device's for the same samples up to float rounding.
    #[arg(long, conflicts_with = "device")]
    pub devices: Option<String>,
    /// Threads that prepare samples (0: on the training thread).
    #[arg(long, default_value_t = 1)]
    pub workers: usize,
    #[command(flatten)]
    pub run: RunArgs,
}

fn parse_paths(s: &str) -> std::result::Result<PamPaths, String> {
    serde_json::from_value(serde_json::Value::String(s.into()))
        .map_err(|_| format!("{s:?}: expected both, channel_only, geometric_only or none"))
}

/// `--data`, which every format but online needs.
pub(super) fn data_path(args: &PoseArgs) -> Result<&Path> {
    args.data.as_deref().ok_or_else(|| {
        TrainError::Invalid(format!(
            "--data: required with --format {} (only --format online trains without files)",
            args.format.name()
        ))
    })
}
