//! The object catalogue: the models a dataset is rendered from, trained on and evaluated
//! with, each with its BOP id, name, mesh in millimetres and BOP info.
//!
//! [`Catalogue::load`] reads either layout the real data comes in:
//! - **BOP**: `dir/models/obj_XXXXXX.ply` with `models_info.json` (or `dir` itself holding
//!   them); millimetres; names from the LineMod / YCB-Video tables when the folder is
//!   recognised (`lm`, `lmo`, `ycbv`, ...), else from [`OBJECT_NAMES_FILE`] in the models
//!   folder or beside it (pam writes one with every models folder), else `obj_XXXXXX`.
//! - **YCB-Video**: `dir/<name>/textured.obj` (or `<name>/google_16k/textured.obj`), in metres,
//!   converted to millimetres; ids from the YCB-Video table, unknown names after 21 in name
//!   order; info computed from the mesh.
//!
//! Objects are always held in id order, and loading (parallel) is deterministic.
//!
//! - [`Catalogue`] (here): the set of models, by id and name, and its files.
//! - `dataset`: the known datasets' id and name tables ([`Dataset`]).
//! - `options`: what to load ([`CatalogueOptions`], [`ObjectRef`]).
//! - `object_names`: the names file BOP does not have ([`OBJECT_NAMES_FILE`]).
//! - `load`: reading a BOP or YCB-Video models folder ([`Catalogue::load`]).

mod dataset;
mod load;
mod object_names;
mod options;

pub use dataset::{Dataset, LM_BENCHMARK_IDS, LM_OBJECTS, YCBV_OBJECTS};
pub use object_names::OBJECT_NAMES_FILE;
pub use options::{CatalogueOptions, ObjectRef};

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::model::{ModelInfo, ObjectModel};
use crate::models_info::write_models_info;

/// Where a catalogue came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `models/obj_XXXXXX.ply` with `models_info.json`.
    Bop,
    /// `<name>/textured.obj` folders, metres on disk.
    YcbVideo,
    /// Built in memory ([`Catalogue::from_models`]).
    InMemory,
}

/// A set of object models in id order.
#[derive(Debug, Clone)]
pub struct Catalogue {
    /// Sorted by id; ids and names are unique.
    pub objects: Vec<ObjectModel>,
    /// The dataset whose id/name table and DenseFusion symmetric list apply, if known.
    pub dataset: Option<Dataset>,
    pub layout: Layout,
}

impl Catalogue {
    /// A catalogue of the given models, sorted by id. Duplicate ids or names are an error.
    pub fn from_models(mut objects: Vec<ObjectModel>) -> Result<Catalogue> {
        objects.sort_by_key(|m| m.id);
        for w in objects.windows(2) {
            if w[0].id == w[1].id {
                return Err(Error::Invalid(format!(
                    "two objects have id {} ({:?} and {:?}); ids must be unique",
                    w[0].id, w[0].name, w[1].name
                )));
            }
        }
        let mut names: Vec<&str> = objects.iter().map(|m| m.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::Invalid(format!(
                "two objects are named {:?}; names must be unique",
                w[0]
            )));
        }
        Ok(Catalogue {
            objects,
            dataset: None,
            layout: Layout::InMemory,
        })
    }

    /// The object with BOP id `id`.
    pub fn get(&self, id: u32) -> Option<&ObjectModel> {
        let i = self.objects.binary_search_by_key(&id, |m| m.id).ok()?;
        Some(&self.objects[i])
    }

    pub fn by_name(&self, name: &str) -> Option<&ObjectModel> {
        self.objects.iter().find(|m| m.name == name)
    }

    /// The ids, increasing.
    pub fn ids(&self) -> Vec<u32> {
        self.objects.iter().map(|m| m.id).collect()
    }

    /// The names, in id order.
    pub fn names(&self) -> Vec<&str> {
        self.objects.iter().map(|m| m.name.as_str()).collect()
    }

    pub fn len(&self) -> usize {
        self.objects.len()
    }

    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }

    pub fn iter(&self) -> std::slice::Iter<'_, ObjectModel> {
        self.objects.iter()
    }

    /// Whether object `id` is symmetric: its info declares a symmetry, or the dataset's
    /// DenseFusion list names it (YCB-Video folders carry no BOP symmetries). `false` for an
    /// id not in the catalogue.
    pub fn is_symmetric(&self, id: u32) -> bool {
        self.get(id).is_some_and(|m| {
            m.info.is_symmetric()
                || self
                    .dataset
                    .is_some_and(|d| d.densefusion_symmetric().contains(&id))
        })
    }

    /// The ids [`Catalogue::is_symmetric`] accepts, increasing.
    pub fn symmetric_ids(&self) -> Vec<u32> {
        self.ids()
            .into_iter()
            .filter(|&id| self.is_symmetric(id))
            .collect()
    }

    /// The info of every object, by id.
    pub fn models_info(&self) -> BTreeMap<u32, ModelInfo> {
        self.objects
            .iter()
            .map(|m| (m.id, m.info.clone()))
            .collect()
    }

    /// Writes `dir/models_info.json` for every object (the meshes are written separately).
    pub fn save_bop_models_info(&self, dir: &Path) -> Result<()> {
        write_models_info(&dir.join("models_info.json"), &self.models_info())
    }

    /// Writes `dir/`[`OBJECT_NAMES_FILE`]: every object's name by id.
    pub fn save_object_names(&self, dir: &Path) -> Result<()> {
        object_names::write_object_names(dir, &self.objects)
    }
}

impl<'a> IntoIterator for &'a Catalogue {
    type Item = &'a ObjectModel;
    type IntoIter = std::slice::Iter<'a, ObjectModel>;
    fn into_iter(self) -> Self::IntoIter {
        self.objects.iter()
    }
}
