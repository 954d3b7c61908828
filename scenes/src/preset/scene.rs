//! `[scene]`: the support surface, the room and how objects are placed on it.

use serde::{Deserialize, Serialize};

use super::range::Range;

/// What the objects rest on. The support's top face is the plane z = 0 of the scene frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Support {
    /// An infinite-looking floor plane (BlenderProc's room floor).
    Floor,
    /// A finite table top with visible edges; the floor below it is not rendered.
    Table,
    /// No visible support: `physics` drops objects onto an invisible plane z = 0 and the
    /// background stays empty; `stable` placement needs a visible support.
    None,
}

/// How object poses are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// Drop from random poses above the support and let rigid-body physics settle them
    /// (BlenderProc's ycbv/tless recipes): piles, contacts, leaning objects.
    Physics,
    /// Rejection sampling of resting poses on the support, no physics (BlenderProc's
    /// `sample_poses_on_surface`, its lm recipe): no interpenetration, no stacking.
    Stable,
}

/// `[scene.physics]`: the drop-and-settle simulation. The defaults are BlenderProc's BOP
/// values (`simulate_physics_and_fix_final_poses`, `enable_rigidbody`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// Heights of the objects' start positions above the support, mm.
    pub drop_height_mm: Range<f64>,
    /// Simulated time; the simulation stops at `min` once every object rests, at `max` in any
    /// case, seconds.
    pub settle_time_s: Range<f64>,
    /// Solver substeps per 1/24 s frame.
    pub substeps: u32,
    /// Constraint-solver iterations per substep.
    pub solver_iterations: u32,
    /// Coulomb friction coefficient of objects and support (BlenderProc sets 100: no sliding).
    pub friction: f64,
    /// Linear and angular velocity damping per second, in [0, 1].
    pub damping: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Physics {
            drop_height_mm: Range::new(0.0, 600.0),
            settle_time_s: Range::new(3.0, 10.0),
            substeps: 20,
            solver_iterations: 25,
            friction: 100.0,
            damping: 0.99,
        }
    }
}

/// `[scene]`: support, walls and placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneSetup {
    /// The support surface.
    pub support: Support,
    /// Support size along x and y, mm (BlenderProc's room floor: 4000 x 4000).
    pub support_size_mm: [f64; 2],
    /// A random procedural texture on the support and walls per scene, instead of plain grey.
    pub random_texture: bool,
    /// Four walls around the support.
    pub walls: bool,
    /// Wall height, mm.
    pub wall_height_mm: f64,
    /// How poses are found.
    pub placement: Placement,
    /// The area, centred on the scene origin, in which object centres start (physics) or are
    /// placed (stable): x and y extent, mm.
    pub placement_area_mm: [f64; 2],
    /// `stable` only: whether objects keep their model +z up with a random yaw (LineMod and
    /// BOP models are upright along +z), instead of any resting face of the convex hull.
    pub upright: bool,
    /// `stable` only: allowed distance between an object's centre and its nearest neighbour's,
    /// mm (BlenderProc's lm recipe: 10-200).
    pub neighbour_distance_mm: Range<f64>,
    /// Placement attempts per object before the scene gives up on it.
    pub max_tries: u32,
    /// `physics` only: the simulation.
    pub physics: Physics,
    /// Specular level of the support and the walls, in [0, 1] (default 0-0.3). A range here
    /// rescales the default draw, so setting it changes no other draw.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_specular: Option<Range<f64>>,
    /// Roughness of the support and the walls, in [0, 1] (default 0.4-1), rescaled likewise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_roughness: Option<Range<f64>>,
}

impl Default for SceneSetup {
    fn default() -> Self {
        SceneSetup {
            support: Support::Floor,
            support_size_mm: [2000.0, 2000.0],
            random_texture: true,
            walls: false,
            wall_height_mm: 2000.0,
            placement: Placement::Stable,
            placement_area_mm: [400.0, 400.0],
            upright: false,
            neighbour_distance_mm: Range::new(10.0, 200.0),
            max_tries: 200,
            physics: Physics::default(),
            surface_specular: None,
            surface_roughness: None,
        }
    }
}
