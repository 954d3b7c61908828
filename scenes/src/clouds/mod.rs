//! Point-cloud classification sets (ModelNet40 and sets made like it): which shapes there are,
//! of which class and split, and their point clouds.
//!
//! Two on-disk layouts are read into one [`ClassCloudSet`]:
//! - the ModelNet40 meshes, `ROOT/<class>/{train,test}/<class>_NNNN.off` ([`modelnet`]):
//!   each cloud is sampled on the mesh surface, uniformly by area, from a seed derived from
//!   (run seed, item index);
//! - `modelnet40_normal_resampled` ([`resampled`]), the PointNet++ release: a shape-name list,
//!   train and test lists, and one `x,y,z,nx,ny,nz` text file of 10000 points per shape.
//!
//! [`writer`] writes any set in the second layout, so clouds made here (rendered views, meshes
//! sampled once) read back through the same reader.
//!
//! Both readers normalise to the unit sphere as PointNet++'s loader does (centroid, then max
//! norm; see [`cloud`]). PointNet's and DGCNN's own loaders read the pre-sampled
//! `modelnet40_ply_hdf5_2048` files instead, which come normalised and are not renormalised
//! in their code.

pub mod cloud;
pub mod modelnet;
pub mod resampled;
pub mod writer;

use std::path::{Path, PathBuf};

pub use cloud::{Normalisation, PointCloud};
pub use writer::ResampledWriter;

use crate::error::{Error, Result};

/// Train or test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Split {
    Train,
    Test,
}

impl Split {
    /// `train` or `test`: the ModelNet folder and list-file word.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

/// Which layout a set was read from (it decides how [`ClassCloudSet::load`] makes a cloud).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SetLayout {
    /// ModelNet40 OFF meshes: clouds are sampled on the surface.
    ModelNetOff,
    /// `modelnet40_normal_resampled` text clouds; `prefix` is the list files' prefix
    /// (`modelnet40`, or `modelnet10` for the 10-class subset).
    Resampled { prefix: String },
}

/// One shape of a set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CloudItem {
    /// Index into [`ClassCloudSet::class_names`].
    pub class_id: usize,
    pub split: Split,
    /// File stem, e.g. `airplane_0001`.
    pub name: String,
    /// The mesh (`.off`) or point file (`.txt`).
    pub path: PathBuf,
}

/// How many points a cloud gets and how they are chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudOptions {
    /// Points per cloud (PointNet and DGCNN train on 1024).
    pub points: usize,
    /// Run seed; each item draws from a seed derived from it and its index.
    pub seed: u64,
    /// Keep the normals (surface normals for meshes, the file's for resampled sets).
    pub normals: bool,
    /// How points are taken from a resampled file (meshes are always sampled by area).
    pub selection: Selection,
    /// Move to the unit sphere (centroid at 0, max norm 1).
    pub normalize: bool,
}

impl Default for CloudOptions {
    fn default() -> Self {
        CloudOptions {
            points: 1024,
            seed: 0,
            normals: false,
            selection: Selection::First,
            normalize: true,
        }
    }
}

/// How points are taken from a file that holds more than needed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// The first N, as PointNet++'s loader does (the files are in random order already).
    First,
    /// N distinct points drawn from the item's seed, in file order.
    Random,
}

/// A classification set: class names (index = class id) and its shapes.
#[derive(Debug, Clone)]
pub struct ClassCloudSet {
    pub root: PathBuf,
    pub layout: SetLayout,
    /// Class names; a class's id is its index. Sorted for the OFF layout; the shape-name
    /// file's order for a resampled set (the published file is sorted, so the ids agree).
    pub class_names: Vec<String>,
    /// Every shape: the OFF layout lists them by class, then split, then name; a resampled set
    /// lists the train list, then the test list, in file order.
    pub items: Vec<CloudItem>,
}

impl ClassCloudSet {
    /// Reads `root` as a resampled set when it holds `modelnet40_shape_names.txt` (or
    /// `shape_names.txt`), else as a ModelNet OFF tree.
    pub fn open(root: &Path) -> Result<ClassCloudSet> {
        if resampled::shape_names_file(root, resampled::MODELNET40).is_some() {
            resampled::open(root, resampled::MODELNET40)
        } else {
            modelnet::open(root)
        }
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    pub fn class_count(&self) -> usize {
        self.class_names.len()
    }

    /// The id of class `name`.
    pub fn class_id(&self, name: &str) -> Option<usize> {
        self.class_names.iter().position(|n| n == name)
    }

    /// Indices (into [`ClassCloudSet::items`]) of the items of `split`, in listing order.
    pub fn split_indices(&self, split: Split) -> Vec<usize> {
        (0..self.items.len())
            .filter(|&i| self.items[i].split == split)
            .collect()
    }

    /// Items per class in `split` (index = class id).
    pub fn class_counts(&self, split: Split) -> Vec<usize> {
        let mut counts = vec![0; self.class_names.len()];
        for item in self.items.iter().filter(|i| i.split == split) {
            counts[item.class_id] += 1;
        }
        counts
    }

    /// The cloud of item `index`: sampled on its mesh or read from its file, then normalised
    /// as `options` say. Deterministic in (options, index).
    pub fn load(&self, index: usize, options: &CloudOptions) -> Result<PointCloud> {
        let item = self.items.get(index).ok_or_else(|| {
            Error::Invalid(format!(
                "item {index} of a set of {} items ({})",
                self.items.len(),
                self.root.display()
            ))
        })?;
        let seed = cloud::item_seed(options.seed, index as u64);
        let mut cloud = match self.layout {
            SetLayout::ModelNetOff => modelnet::sample_mesh(&item.path, options.points, seed)?,
            SetLayout::Resampled { .. } => {
                resampled::load_points(&item.path, options.points, options.selection, seed)?
            }
        };
        if !options.normals {
            cloud = cloud.without_normals();
        }
        if options.normalize {
            cloud.normalize_unit_sphere();
        }
        Ok(cloud)
    }
}

/// A file or folder name that is not hidden or macOS debris (`.DS_Store`, `__MACOSX`).
fn is_listed(name: &str) -> bool {
    !name.starts_with('.') && name != "__MACOSX"
}
