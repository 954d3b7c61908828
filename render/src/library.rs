//! The render-ready form of loaded models: every mesh that can appear in a scene, with its BVH,
//! built once per run.

use rayon::prelude::*;
use scenes::ObjectModel;

use crate::accel::Blas;

/// One model of the run.
pub struct LibraryModel {
    /// Mesh in mm, BOP id and name, info (diameter, symmetries).
    pub object: ObjectModel,
    pub blas: Blas,
    /// Targets are annotated in the output; distractors only occlude.
    pub is_target: bool,
}

/// All models of a run, targets first (in catalogue order), then distractors.
pub struct ModelLibrary {
    pub models: Vec<LibraryModel>,
}

impl ModelLibrary {
    /// Builds the BVHs of `targets` and `distractors` in parallel; the order is kept, so the
    /// library is the same for any thread count.
    pub fn build(targets: Vec<ObjectModel>, distractors: Vec<ObjectModel>) -> ModelLibrary {
        let tagged: Vec<(ObjectModel, bool)> = targets
            .into_iter()
            .map(|m| (m, true))
            .chain(distractors.into_iter().map(|m| (m, false)))
            .collect();
        let models = tagged
            .into_par_iter()
            .map(|(object, is_target)| LibraryModel {
                blas: Blas::build(&object.mesh),
                object,
                is_target,
            })
            .collect();
        ModelLibrary { models }
    }

    /// Indices of the target models.
    pub fn targets(&self) -> Vec<usize> {
        (0..self.models.len())
            .filter(|&i| self.models[i].is_target)
            .collect()
    }

    /// Indices of the distractor models.
    pub fn distractors(&self) -> Vec<usize> {
        (0..self.models.len())
            .filter(|&i| !self.models[i].is_target)
            .collect()
    }
}
