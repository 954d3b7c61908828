//! Loading a run's models: the preset's object set read from the user's `--models` folder (or
//! built in), split into annotated targets and distractors.

use std::path::Path;

use scenes::catalogue::{Catalogue, CatalogueOptions};
use scenes::preset::{DistractorSource, ObjectSet, Preset};
use scenes::{Error, LoadOptions, ObjectModel, Result};

/// Largest texture side kept in memory: object textures cover a few hundred pixels in a
/// 640x480 frame, and the YCB 4096x4096 textures would take 48 MiB each.
pub const MAX_TEXTURE_SIZE: u32 = 1024;

/// The catalogue targets are drawn from (with its BOP ids and names, written to the dataset's
/// `models/`) and the distractor models (rendered, never annotated).
pub struct RunModels {
    pub targets: Catalogue,
    pub distractors: Vec<ObjectModel>,
    /// The targets are in YCB-Video's `points.xyz` frame (else in their meshes' own frame).
    pub points_frame: bool,
}

/// Loads the object set named by the preset. `models_dir` is required for the `ycbv`, `lm`
/// and `folder` sets; the built-in set needs none. YCB-Video meshes move into YCB-Video's
/// `points.xyz` frame when `models_dir` holds `<name>/points.xyz` for every object (YCB-Video's
/// own `models/` folder); see [`load_run_models_with`].
pub fn load_run_models(preset: &Preset, models_dir: Option<&Path>) -> Result<RunModels> {
    load_run_models_with(preset, models_dir, None)
}

/// [`load_run_models`], with `points_dir` (YCB-Video's `models/` folder, `<name>/points.xyz`)
/// naming the frame the `ycbv` set's meshes, poses and written models take: the one YCB-Video's
/// and BOP ycbv's poses refer to, so that weights trained on the data score real frames
/// unchanged. Without it, a `models_dir` holding every object's `points.xyz` serves.
pub fn load_run_models_with(
    preset: &Preset,
    models_dir: Option<&Path>,
    points_dir: Option<&Path>,
) -> Result<RunModels> {
    let mut run = load_in_mesh_frame(preset, models_dir)?;
    if preset.objects.set != ObjectSet::Ycbv {
        if let Some(dir) = points_dir {
            return Err(Error::Invalid(format!(
                "--points {}: the points.xyz frame is YCB-Video's; preset {:?} renders the \
                 {:?} object set",
                dir.display(),
                preset.name,
                preset.objects.set
            )));
        }
        return Ok(run);
    }
    let found_beside = || {
        models_dir.filter(|dir| {
            run.targets
                .iter()
                .all(|m| scenes::real::mesh_offset::points_xyz_path(dir, &m.name).is_file())
        })
    };
    if let Some(dir) = points_dir.or_else(found_beside) {
        scenes::real::mesh_offset::to_points_frame(&mut run.targets, dir)?;
        run.points_frame = true;
    }
    Ok(run)
}

fn load_in_mesh_frame(preset: &Preset, models_dir: Option<&Path>) -> Result<RunModels> {
    let set = preset.objects.set;
    let full = match (set, models_dir) {
        (ObjectSet::Builtin, None) => Catalogue::builtin(),
        (ObjectSet::Builtin, Some(dir)) => {
            return Err(Error::Invalid(format!(
                "preset {:?} uses the built-in objects, but --models {} was given; set \
                 objects.set = \"folder\" in the preset to render that folder",
                preset.name,
                dir.display()
            )));
        }
        (_, None) => {
            return Err(Error::Invalid(format!(
                "preset {:?} renders the {set:?} object set: give its models folder with \
                 --models DIR (a BOP models folder or YCB-Video <name>/textured.obj folders)",
                preset.name
            )));
        }
        (_, Some(dir)) => {
            if !dir.is_dir() {
                return Err(Error::io(
                    dir,
                    std::io::Error::new(std::io::ErrorKind::NotFound, "models folder not found"),
                ));
            }
            let options = CatalogueOptions {
                mesh: LoadOptions {
                    max_texture_size: Some(MAX_TEXTURE_SIZE),
                    skip_textures: false,
                },
                ..Default::default()
            };
            Catalogue::load(dir, &options)?
        }
    };
    let known: Vec<(u32, &str)> = full.iter().map(|m| (m.id, m.name.as_str())).collect();
    let selected = preset.selected_objects(&known)?;
    let chosen: Vec<ObjectModel> = selected.iter().map(|&i| full.objects[i].clone()).collect();
    let distractors = match preset.objects.distractor_source {
        DistractorSource::Set => unselected(&full, &selected),
        // Built-in shapes as distractors, except those that are targets themselves: an
        // unannotated copy of a target would teach the network to ignore it.
        DistractorSource::Builtin if set == ObjectSet::Builtin => unselected(&full, &selected),
        DistractorSource::Builtin => Catalogue::builtin().objects,
    };
    let mut targets = Catalogue::from_models(chosen)?;
    targets.dataset = full.dataset;
    targets.layout = full.layout;
    Ok(RunModels {
        targets,
        distractors,
        points_frame: false,
    })
}

fn unselected(full: &Catalogue, selected: &[usize]) -> Vec<ObjectModel> {
    (0..full.len())
        .filter(|i| !selected.contains(i))
        .map(|i| full.objects[i].clone())
        .collect()
}
