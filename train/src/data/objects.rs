//! The objects of a training run: each one's class index, its symmetric flag and a fixed pool
//! of model points in metres.
//!
//! DenseFusion draws a fresh subset of M mesh vertices for every sample
//! (`datasets/*/dataset.py`). Our procedural meshes have few or unevenly spread vertices (a box
//! has 8), so each object gets a pool of points drawn uniformly over its surface once, from the
//! run's seed, and every sample takes a fresh random subset of M of the pool.

use std::collections::BTreeMap;

use scenes::Catalogue;

use super::seeds::derive_seed;
use crate::error::{Result, TrainError};

/// One object of the run.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectEntry {
    /// The catalogue's object id.
    pub obj_id: u32,
    /// Index into the run's object list (the network's class output).
    pub class: usize,
    /// Trained with DenseFusion's symmetric loss ([`Catalogue::is_symmetric`]).
    pub symmetric: bool,
    /// Points uniform over the surface, object frame, **metres**.
    pub pool_m: Vec<[f32; 3]>,
}

/// obj_id -> [`ObjectEntry`], for the objects a run trains on.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectTable {
    /// In class order.
    entries: Vec<ObjectEntry>,
    by_id: BTreeMap<u32, usize>,
}

impl ObjectTable {
    /// The pool size used unless a run asks for another: well above DenseFusion's 500 and
    /// 2600 model points per sample, so that subsets differ from sample to sample.
    pub const DEFAULT_POOL_SIZE: usize = 4096;

    /// The table of `obj_ids` (class `i` is `obj_ids[i]`), with `pool_size` surface points
    /// per object drawn from `seed`. Fails when the list is empty, names an id twice or an id
    /// the catalogue lacks, or an object's mesh has no surface to sample.
    pub fn from_catalogue(
        catalogue: &Catalogue,
        obj_ids: &[u32],
        pool_size: usize,
        seed: u64,
    ) -> Result<ObjectTable> {
        if obj_ids.is_empty() {
            return Err(TrainError::Invalid(
                "the run's object list is empty; expected at least one object id".into(),
            ));
        }
        if pool_size == 0 {
            return Err(TrainError::Invalid(
                "the model-point pool size must be at least 1".into(),
            ));
        }
        let mut by_id = BTreeMap::new();
        let mut entries = Vec::with_capacity(obj_ids.len());
        for (class, &obj_id) in obj_ids.iter().enumerate() {
            if by_id.insert(obj_id, class).is_some() {
                return Err(TrainError::Invalid(format!(
                    "object id {obj_id} appears twice in the run's object list {obj_ids:?}"
                )));
            }
            let model = catalogue.get(obj_id).ok_or_else(|| {
                TrainError::Invalid(format!(
                    "object id {obj_id} is not in the catalogue; it has {:?}",
                    catalogue.ids()
                ))
            })?;
            // Seeded by object id, not class, so a run's pools do not depend on list order.
            let points = model.surface_points(pool_size, derive_seed(seed, &[u64::from(obj_id)]));
            if points.len() != pool_size {
                return Err(TrainError::Invalid(format!(
                    "object {obj_id} ({}): its mesh has no surface to draw model points from",
                    model.name
                )));
            }
            let pool_m = points
                .iter()
                .map(|p| (p.as_dvec3() / 1000.0).as_vec3().to_array())
                .collect();
            entries.push(ObjectEntry {
                obj_id,
                class,
                symmetric: catalogue.is_symmetric(obj_id),
                pool_m,
            });
        }
        Ok(ObjectTable { entries, by_id })
    }

    /// The entry of `obj_id`, if the run trains on it.
    pub fn get(&self, obj_id: u32) -> Option<&ObjectEntry> {
        self.by_id.get(&obj_id).map(|&i| &self.entries[i])
    }

    pub fn contains(&self, obj_id: u32) -> bool {
        self.by_id.contains_key(&obj_id)
    }

    /// The entries in class order.
    pub fn entries(&self) -> &[ObjectEntry] {
        &self.entries
    }

    /// The object ids in class order.
    pub fn ids(&self) -> Vec<u32> {
        self.entries.iter().map(|e| e.obj_id).collect()
    }

    /// Number of objects (classes).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The smallest pool: the largest M every object can serve without repeating a point.
    pub fn pool_size(&self) -> usize {
        self.entries
            .iter()
            .map(|e| e.pool_m.len())
            .min()
            .unwrap_or(0)
    }
}
