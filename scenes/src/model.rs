//! Object models: a mesh in millimetres with its BOP `models_info.json` entry.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::geometry::Pose;
use crate::mesh::Mesh;

/// A continuous rotational symmetry as BOP writes it: rotation about `axis` through `offset_mm`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContinuousSymmetry {
    pub axis: [f64; 3],
    /// A point on the axis, in millimetres.
    pub offset_mm: [f64; 3],
}

/// What BOP's `models_info.json` says of one model. Lengths in millimetres.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelInfo {
    /// Largest distance between two vertices, mm.
    pub diameter_mm: f64,
    /// Bounding-box minimum corner, mm.
    pub min_mm: [f64; 3],
    /// Bounding-box extent, mm.
    pub size_mm: [f64; 3],
    /// Discrete symmetries: model-frame transforms (translation in mm) that leave the
    /// object's appearance unchanged.
    pub symmetries_discrete: Vec<Pose>,
    pub symmetries_continuous: Vec<ContinuousSymmetry>,
}

impl ModelInfo {
    /// Whether any symmetry is declared: such objects are evaluated with ADD-S and trained
    /// with DenseFusion's symmetric loss.
    pub fn is_symmetric(&self) -> bool {
        !self.symmetries_discrete.is_empty() || !self.symmetries_continuous.is_empty()
    }
}

/// One object of a catalogue: BOP id, name, mesh in millimetres and its info.
#[derive(Debug, Clone)]
pub struct ObjectModel {
    /// BOP object id (1-based).
    pub id: u32,
    pub name: String,
    /// The mesh, positions in millimetres.
    pub mesh: Arc<Mesh>,
    pub info: ModelInfo,
}
