//! Built-in procedural objects: the models pam renders, trains and evaluates on when no model
//! folder is given.
//!
//! Each is a YCB-like tabletop object in millimetres, origin at its bounding-box centre, +Z up
//! when it rests upright, built from a few parametric primitives (see `primitives.rs`): a closed
//! triangle mesh (watertight once coincident positions are welded; vertices are split along
//! creases and UV seams), counter-clockwise outward winding, per-vertex normals (smooth on
//! curved surfaces, hard along creases), UVs in `[0, 1]` and a seeded procedural texture.
//! Objects made of several parts (the mug's handle, the drill's chuck) are unions of closed
//! parts that overlap where they join, which a ray tracer renders as the union.
//!
//! The textures break the symmetries of the shapes (a label on one side of the can, a sticker
//! on the banana), so most objects declare none. Two keep one on purpose, so that the
//! symmetric paths of training and evaluation (ADD-S, the symmetric loss) have something to
//! work on: the `bowl`, whose texture depends only on height (continuous about Z, like YCB's
//! bowl), and the `brick`, whose texture is laid out to survive a half turn about Z.
//! Everything is deterministic to the byte: no clock, no unseeded randomness.

mod builder;
mod groceries;
mod primitives;
mod textures;
mod tools;

use crate::geometry::Pose;
use crate::mesh::Mesh;
use crate::model::ContinuousSymmetry;

/// One built-in object.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltinShape {
    /// Lowercase snake_case, unique among the built-in shapes.
    pub name: &'static str,
    /// Millimetres, origin at the bounding-box centre, +Z up when resting upright.
    pub mesh: Mesh,
    /// Continuous symmetries of the textured appearance (BOP `symmetries_continuous`).
    pub symmetries_continuous: Vec<ContinuousSymmetry>,
    /// Discrete symmetries of the textured appearance, identity excluded (BOP
    /// `symmetries_discrete`; translation in mm).
    pub symmetries_discrete: Vec<Pose>,
}

impl BuiltinShape {
    fn plain(name: &'static str, mesh: Mesh) -> Self {
        BuiltinShape {
            name,
            mesh,
            symmetries_continuous: Vec::new(),
            symmetries_discrete: Vec::new(),
        }
    }
}

/// Builds one shape's mesh.
type MakeMesh = fn() -> Mesh;

/// The shapes in their fixed order, with their builders.
const SHAPES: &[(&str, MakeMesh)] = &[
    ("can", groceries::can),
    ("cracker_box", groceries::cracker_box),
    ("sugar_box", groceries::sugar_box),
    ("bowl", groceries::bowl),
    ("mug", groceries::mug),
    ("banana", groceries::banana),
    ("clamp", tools::clamp),
    ("drill", tools::drill),
    ("brick", tools::brick),
    ("wood_block", tools::wood_block),
    ("marker", tools::marker),
];

fn build(name: &'static str, make: MakeMesh) -> BuiltinShape {
    let mut shape = BuiltinShape::plain(name, make());
    match name {
        "bowl" => shape.symmetries_continuous.push(ContinuousSymmetry {
            axis: [0.0, 0.0, 1.0],
            offset_mm: [0.0, 0.0, 0.0],
        }),
        "brick" => shape.symmetries_discrete.push(tools::half_turn_z()),
        _ => {}
    }
    shape
}

/// Every built-in shape, in a fixed order (the catalogue's object ids follow it).
pub fn builtin_shapes() -> Vec<BuiltinShape> {
    SHAPES
        .iter()
        .map(|&(name, make)| build(name, make))
        .collect()
}

/// The built-in shape called `name`, if there is one.
pub fn builtin_shape(name: &str) -> Option<BuiltinShape> {
    SHAPES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|&(name, make)| build(name, make))
}

/// The names of the built-in shapes, in order, without building them.
pub fn builtin_shape_names() -> Vec<&'static str> {
    SHAPES.iter().map(|(n, _)| *n).collect()
}
