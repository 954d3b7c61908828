//! `pam-infer eval`: scores a BOP results CSV against a BOP split with ground truth and prints
//! (or writes) the LineMod / YCB-Video tables.

use std::path::{Path, PathBuf};

use pam_infer::eval::{EvalOptions, EvalReport, SymmetrySource, evaluate};
use pam_infer::{InferError, Result};
use scenes::bop::{BopSplit, read_results};
use scenes::catalogue::{CatalogueOptions, Dataset};
use scenes::{Catalogue, LoadOptions};

/// `--symmetry`, as [`SymmetrySource`].
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum SymmetryArg {
    /// DenseFusion's lists for LineMod and YCB-Video; for a catalogue of neither dataset,
    /// the models' BOP symmetries.
    #[value(name = "densefusion")]
    DenseFusion,
    /// The `symmetries_discrete` / `symmetries_continuous` of `models_info.json`.
    Bop,
    /// Either of the two.
    Either,
}

impl From<SymmetryArg> for SymmetrySource {
    fn from(s: SymmetryArg) -> Self {
        match s {
            SymmetryArg::DenseFusion => SymmetrySource::DenseFusion,
            SymmetryArg::Bop => SymmetrySource::Bop,
            SymmetryArg::Either => SymmetrySource::Either,
        }
    }
}

/// What is scored against what: the arguments `eval` and `report` share.
#[derive(clap::Args, Debug)]
pub struct ScoringArgs {
    /// The results CSV (BOP format: scene_id,im_id,obj_id,score,R,t,time; t in mm).
    #[arg(long)]
    pub results: PathBuf,
    /// A BOP split folder with ground truth (e.g. DATASET/test), holding scene folders.
    #[arg(long)]
    pub dataset: PathBuf,
    /// The models folder (models_info.json and obj_XXXXXX.ply, mm). Default: the split's
    /// DATASET/models_eval, else DATASET/models.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Which objects count as symmetric (ADD-S in the LineMod test).
    #[arg(long, value_enum, default_value_t = SymmetryArg::DenseFusion)]
    pub symmetry: SymmetryArg,
    /// Evaluate only the images that have an estimate (e.g. YCB-Video keyframes), instead of
    /// every annotated image of the split.
    #[arg(long)]
    pub only_estimated_images: bool,
    /// The benchmark (lm, lmo, ycbv): object names, DenseFusion's symmetric lists and the
    /// table layout. Default: recognised from the models folder's name.
    #[arg(long, value_parser = parse_benchmark)]
    pub benchmark: Option<Dataset>,
    /// Evaluate only these object ids (e.g. the objects a network was trained for).
    #[arg(long, value_delimiter = ',')]
    pub objects: Vec<u32>,
}

#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    pub scoring: ScoringArgs,
    /// Write the report here (atomically) instead of printing it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the report as JSON (every figure and every instance's distances) instead of
    /// Markdown.
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn parse_benchmark(s: &str) -> std::result::Result<Dataset, String> {
    Dataset::from_folder_name(s)
        .ok_or_else(|| format!("unknown benchmark {s:?}; expected lm, lmo or ycbv"))
}

/// The models folder of a split: `--models`, else `DATASET/<first of preferred>` that exists.
pub(crate) fn models_dir(
    split: &Path,
    models: Option<&Path>,
    preferred: &[&str],
) -> Result<PathBuf> {
    if let Some(m) = models {
        return Ok(m.to_path_buf());
    }
    let root = split
        .canonicalize()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| split.join(".."));
    preferred
        .iter()
        .map(|name| root.join(name))
        .find(|p| p.is_dir())
        .ok_or_else(|| {
            InferError::Invalid(format!(
                "{}: no {} folder beside the split; pass --models",
                root.display(),
                preferred.join(" or ")
            ))
        })
}

/// The catalogue of `dir`, geometry only, with `benchmark`'s names and lists when given.
pub(crate) fn load_catalogue(dir: &Path, benchmark: Option<Dataset>) -> Result<Catalogue> {
    let options = CatalogueOptions {
        mesh: LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
        dataset: benchmark,
        ..Default::default()
    };
    Ok(Catalogue::load(dir, &options)?)
}

/// The estimates, the split and the models of `args`, and the scores.
pub(crate) fn score(args: &ScoringArgs) -> Result<(EvalReport, BopSplit, Catalogue)> {
    let results = read_results(&args.results)?;
    let split = BopSplit::open(&args.dataset)?;
    let models = models_dir(
        &args.dataset,
        args.models.as_deref(),
        &["models_eval", "models"],
    )?;
    let catalogue = load_catalogue(&models, args.benchmark)?;
    tracing::info!(
        "{} estimates from {}, {} models from {}",
        results.len(),
        args.results.display(),
        catalogue.len(),
        models.display()
    );
    let opts = EvalOptions {
        symmetry: args.symmetry.into(),
        only_images_with_estimates: args.only_estimated_images,
        objects: (!args.objects.is_empty()).then(|| args.objects.clone()),
    };
    let report = evaluate(&results, &split, &catalogue, &opts)?;
    if report.unused_estimates > 0 {
        tracing::warn!(
            "{} estimates match no ground-truth instance (extra estimates, or objects and \
             images not annotated in {})",
            report.unused_estimates,
            args.dataset.display()
        );
    }
    Ok((report, split, catalogue))
}

pub fn run(args: EvalArgs) -> Result<()> {
    let (report, _, _) = score(&args.scoring)?;
    let text = if args.json {
        serde_json::to_string_pretty(&report)
            .map_err(|e| InferError::Invalid(format!("cannot serialise the report: {e}")))?
            + "\n"
    } else {
        report.to_markdown()
    };
    match &args.out {
        Some(path) => {
            scenes::io::write_atomic(path, text.as_bytes())?;
            tracing::info!("wrote {}", path.display());
        }
        None => print!("{text}"),
    }
    Ok(())
}
