//! The models a run trains on: model files (`--models` or the folder the format implies) or
//! the render preset's models for online training.

use std::path::{Path, PathBuf};

use pam_render::models::{RunModels, load_run_models};
use pam_train::{Result, TrainError};
use scenes::Catalogue;
use scenes::catalogue::CatalogueOptions;
use scenes::preset::Preset;

use super::args::{DataFormat, PoseArgs, data_path};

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
pub(super) enum Models {
    /// Model files: --models or the folder the format implies.
    Files { catalogue: Catalogue, dir: PathBuf },
    /// The render preset's models (its catalogue of targets, and the distractors).
    Online {
        preset: Box<Preset>,
        models: Box<RunModels>,
    },
}

impl Models {
    pub(super) fn catalogue(&self) -> &Catalogue {
        match self {
            Models::Files { catalogue, .. } => catalogue,
            Models::Online { models, .. } => &models.targets,
        }
    }
}

/// The models of --format: BOP models beside the split or --models, the YCB-Video root's
/// models/ or --models, --models for linemod, the render preset's for online.
pub(super) fn open_models(args: &PoseArgs) -> Result<Models> {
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
