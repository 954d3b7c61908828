//! Loading a BOP or YCB-Video models folder into a [`Catalogue`]: finding the objects,
//! selecting the ones asked for, and reading their meshes in parallel.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;

use super::dataset::{Dataset, YCBV_OBJECTS};
use super::object_names::read_object_names;
use super::options::{CatalogueOptions, ObjectRef};
use super::{Catalogue, Layout};
use crate::error::{Error, Result};
use crate::mesh::{LoadOptions, Mesh};
use crate::model::{ModelInfo, ObjectModel};
use crate::models_info::read_models_info;

/// One object found on disk, before its mesh is read.
struct Entry {
    id: u32,
    name: String,
    mesh_path: PathBuf,
    /// From models_info.json (BOP); `None` means compute it from the mesh.
    info: Option<ModelInfo>,
}

impl Catalogue {
    /// Loads a BOP or YCB-Video models folder; see the module documentation.
    pub fn load(dir: &Path, options: &CatalogueOptions) -> Result<Catalogue> {
        let (layout, dataset, entries) = if let Some(models) = bop_models_dir(dir) {
            let dataset = options.dataset.or_else(|| detect_dataset(dir));
            (Layout::Bop, dataset, bop_entries(&models, dataset)?)
        } else {
            let entries = ycb_entries(dir)?;
            if entries.is_empty() {
                return Err(Error::format(
                    dir,
                    "folder",
                    "no object models found; expected a BOP models folder (models/ or this \
                     folder holding models_info.json and obj_XXXXXX.ply) or YCB-Video object \
                     folders (<name>/textured.obj)",
                ));
            }
            (Layout::YcbVideo, Some(Dataset::YcbVideo), entries)
        };
        let entries = select(dir, entries, options.objects.as_deref())?;

        // Parallel reads, collected in id order; the first failure in that order is reported
        // so the error does not depend on thread timing.
        let loaded: Vec<Result<ObjectModel>> = entries
            .into_par_iter()
            .map(|e| load_entry(e, layout, &options.mesh))
            .collect();
        let objects = loaded.into_iter().collect::<Result<Vec<_>>>()?;
        Ok(Catalogue {
            objects,
            dataset,
            layout,
        })
    }
}

/// The folder holding `models_info.json`: `dir/models` or `dir` itself.
fn bop_models_dir(dir: &Path) -> Option<PathBuf> {
    [dir.join("models"), dir.to_path_buf()]
        .into_iter()
        .find(|d| d.join("models_info.json").is_file())
}

/// The dataset named by `dir` (`.../lm`) or, for a models folder (`.../lm/models_eval`), by
/// its parent.
fn detect_dataset(dir: &Path) -> Option<Dataset> {
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
    let own = name(dir)?;
    Dataset::from_folder_name(&own).or_else(|| {
        own.starts_with("models")
            .then(|| dir.parent().and_then(name))
            .flatten()
            .and_then(|p| Dataset::from_folder_name(&p))
    })
}

/// `obj_000012.ply` -> 12.
fn bop_mesh_id(file_name: &str) -> Option<u32> {
    let digits = file_name.strip_prefix("obj_")?.strip_suffix(".ply")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

fn list_dir(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        out.push(entry.map_err(|e| Error::io(dir, e))?.path());
    }
    out.sort();
    Ok(out)
}

fn bop_entries(models: &Path, dataset: Option<Dataset>) -> Result<Vec<Entry>> {
    let info_path = models.join("models_info.json");
    let mut infos = read_models_info(&info_path)?;
    let mut meshes = BTreeMap::new();
    for path in list_dir(models)? {
        let id = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(bop_mesh_id);
        if let Some(id) = id.filter(|_| path.is_file()) {
            meshes.insert(id, path);
        }
    }
    for (id, path) in &meshes {
        if !infos.contains_key(id) {
            return Err(Error::format(
                &info_path,
                format!("object \"{id}\""),
                format!(
                    "missing, but {} exists; expected an entry for every obj_XXXXXX.ply",
                    path.display()
                ),
            ));
        }
    }
    // BOP copies often lack a model or two (the shared LineMod copy has no bowl or cup): an
    // entry without a mesh is skipped with a warning, and is an error only when selected.
    let missing: Vec<u32> = infos
        .keys()
        .filter(|id| !meshes.contains_key(id))
        .copied()
        .collect();
    for id in &missing {
        tracing::warn!(
            "{}: object {id} has no {}; skipped",
            info_path.display(),
            models.join(format!("obj_{id:06}.ply")).display()
        );
    }
    let written = read_object_names(models)?;
    let names = |id: u32| {
        written
            .get(&id)
            .cloned()
            .or_else(|| dataset.and_then(|d| d.name_of(id)).map(str::to_string))
            .unwrap_or_else(|| format!("obj_{id:06}"))
    };
    let mut entries: Vec<Entry> = meshes
        .into_iter()
        .map(|(id, mesh_path)| Entry {
            id,
            name: names(id),
            mesh_path,
            info: infos.remove(&id),
        })
        .collect();
    // Keep the mesh-less ones as entries without a path, so that selecting one explains
    // what is missing instead of calling it unknown.
    entries.extend(missing.into_iter().map(|id| Entry {
        id,
        name: names(id),
        mesh_path: PathBuf::new(),
        info: None,
    }));
    entries.sort_by_key(|e| e.id);
    Ok(entries)
}

fn ycb_entries(dir: &Path) -> Result<Vec<Entry>> {
    let mut found = Vec::new();
    for sub in list_dir(dir)?.into_iter().filter(|p| p.is_dir()) {
        let Some(name) = sub.file_name().and_then(|n| n.to_str()).map(str::to_string) else {
            continue;
        };
        let mesh = [
            sub.join("textured.obj"),
            sub.join("google_16k/textured.obj"),
        ]
        .into_iter()
        .find(|p| p.is_file());
        if let Some(mesh_path) = mesh {
            found.push((name, mesh_path));
        }
    }
    // Known names keep their YCB-Video ids; the others follow 21 in name order (`found` is
    // sorted by path, hence by name).
    let mut next = YCBV_OBJECTS.len() as u32 + 1;
    let mut entries: Vec<Entry> = found
        .into_iter()
        .map(|(name, mesh_path)| {
            let id = Dataset::YcbVideo.id_of(&name).unwrap_or_else(|| {
                next += 1;
                next - 1
            });
            Entry {
                id,
                name,
                mesh_path,
                info: None,
            }
        })
        .collect();
    entries.sort_by_key(|e| e.id);
    Ok(entries)
}

/// The selected entries in id order (all when `wanted` is `None`), dropping BOP entries
/// without a mesh unless one is asked for, which is an error.
fn select(dir: &Path, entries: Vec<Entry>, wanted: Option<&[ObjectRef]>) -> Result<Vec<Entry>> {
    let Some(wanted) = wanted else {
        return Ok(entries
            .into_iter()
            .filter(|e| !e.mesh_path.as_os_str().is_empty())
            .collect());
    };
    let mut keep = vec![false; entries.len()];
    for w in wanted {
        let found = entries.iter().position(|e| match w {
            ObjectRef::Id(id) => e.id == *id,
            ObjectRef::Name(n) => e.name == *n,
        });
        let Some(i) = found else {
            let valid: Vec<String> = entries
                .iter()
                .filter(|e| !e.mesh_path.as_os_str().is_empty())
                .map(|e| format!("{} {}", e.id, e.name))
                .collect();
            let what = match w {
                ObjectRef::Id(id) => format!("id {id}"),
                ObjectRef::Name(n) => format!("{n:?}"),
            };
            return Err(Error::Invalid(format!(
                "{}: unknown object {what}; valid objects: {}",
                dir.display(),
                valid.join(", ")
            )));
        };
        if entries[i].mesh_path.as_os_str().is_empty() {
            return Err(Error::Invalid(format!(
                "{}: object {} ({}) is in models_info.json but obj_{:06}.ply is missing",
                dir.display(),
                entries[i].id,
                entries[i].name,
                entries[i].id
            )));
        }
        keep[i] = true;
    }
    Ok(entries
        .into_iter()
        .zip(keep)
        .filter_map(|(e, k)| k.then_some(e))
        .collect())
}

fn load_entry(entry: Entry, layout: Layout, options: &LoadOptions) -> Result<ObjectModel> {
    let mut mesh = Mesh::load(&entry.mesh_path, options)?;
    if layout == Layout::YcbVideo {
        // YCB OBJ files are in metres; everything in a catalogue is in millimetres.
        mesh.scale(1000.0);
    }
    let info = match entry.info {
        Some(info) => info,
        None => ModelInfo::compute(&mesh),
    };
    Ok(ObjectModel {
        id: entry.id,
        name: entry.name,
        mesh: Arc::new(mesh),
        info,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bop_file_and_folder_names() {
        assert_eq!(bop_mesh_id("obj_000012.ply"), Some(12));
        assert_eq!(bop_mesh_id("obj_12.png"), None);
        assert_eq!(
            detect_dataset(Path::new("data/lm/models_eval")),
            Some(Dataset::LineMod)
        );
    }

    #[test]
    fn folders_without_models_are_an_error_naming_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        let e = Catalogue::load(dir.path(), &CatalogueOptions::default()).unwrap_err();
        assert!(
            e.to_string().contains("models_info.json") && e.to_string().contains("textured.obj")
        );
        std::fs::write(dir.path().join("models_info.json"), "{\n}").unwrap();
        std::fs::write(dir.path().join("obj_000004.ply"), "ply").unwrap();
        let e = Catalogue::load(dir.path(), &CatalogueOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("models_info.json")
                && e.contains("object \"4\"")
                && e.contains("obj_000004.ply"),
            "{e}"
        );
    }
}
