//! [`ClassSamples`] over a `scenes` classification set ([`ClassCloudSet`]: ModelNet40's OFF
//! meshes or `modelnet40_normal_resampled`), one split of it.
//!
//! Clouds come from [`ClassCloudSet::load`] with the run's points and seed: mesh surfaces are
//! sampled once per (seed, item) and normalised to the unit sphere unless the run keeps the
//! file's scale; the same item gives the same cloud in every epoch (augmentation then varies
//! it).

use std::path::Path;
use std::sync::Arc;

use scenes::clouds::{ClassCloudSet, CloudOptions, Split};

use super::data::ClassSamples;
use crate::error::{Result, TrainError};

/// One split of a classification set.
#[derive(Debug, Clone)]
pub struct CloudSetSplit {
    set: Arc<ClassCloudSet>,
    split: Split,
    /// Indices into the set's items.
    indices: Vec<usize>,
    options: CloudOptions,
}

impl CloudSetSplit {
    /// The items of `split`, loaded with `options`. Fails on an empty split.
    pub fn new(set: Arc<ClassCloudSet>, split: Split, options: CloudOptions) -> Result<Self> {
        let indices = set.split_indices(split);
        if indices.is_empty() {
            return Err(TrainError::Invalid(format!(
                "{}: the {} split has no clouds",
                set.root.display(),
                split.as_str()
            )));
        }
        Ok(CloudSetSplit {
            set,
            split,
            indices,
            options,
        })
    }

    /// The train and test splits of the set at `root`, `points` points per cloud (the first
    /// ones of a resampled file, an area-uniform sample of a mesh from `seed`), no normals,
    /// normalised to the unit sphere when `normalize`.
    pub fn open_train_test(
        root: &Path,
        points: usize,
        seed: u64,
        normalize: bool,
    ) -> Result<(Self, Self)> {
        let set = Arc::new(ClassCloudSet::open(root)?);
        let options = CloudOptions {
            points,
            seed,
            normals: false,
            normalize,
            ..CloudOptions::default()
        };
        Ok((
            CloudSetSplit::new(set.clone(), Split::Train, options.clone())?,
            CloudSetSplit::new(set, Split::Test, options)?,
        ))
    }

    pub fn split(&self) -> Split {
        self.split
    }

    /// The set the split is of.
    pub fn set(&self) -> &ClassCloudSet {
        &self.set
    }
}

impl ClassSamples for CloudSetSplit {
    fn len(&self) -> usize {
        self.indices.len()
    }

    fn class_names(&self) -> &[String] {
        &self.set.class_names
    }

    fn cloud(&self, i: usize) -> Result<(Vec<[f32; 3]>, usize)> {
        let index = *self.indices.get(i).ok_or_else(|| {
            TrainError::Invalid(format!(
                "cloud {i} of a {} split of {}",
                self.split.as_str(),
                self.indices.len()
            ))
        })?;
        let cloud = self.set.load(index, &self.options)?;
        let points = cloud.points.iter().map(|p| p.to_array()).collect();
        Ok((points, self.set.items[index].class_id))
    }
}
