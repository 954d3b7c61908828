//! What one rendered scene is made of, between composition (placement, views, lights) and
//! the tracer. All lengths in mm; the world frame has +Z up and the support surface at z = 0.

use std::sync::Arc;

use glam::{Affine3A, Vec3};
use scenes::{Mesh, Pose};

use crate::camera::Camera;

/// Surface appearance parameters of one instance, drawn per scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Weight of the specular lobe, 0..1.
    pub specular: f32,
    /// 0 = mirror-like highlight, 1 = broad highlight.
    pub roughness: f32,
    /// Linear RGB multiplier on the albedo (colour jitter); 1 = unchanged.
    pub tint: Vec3,
    /// 0 = dielectric, 1 = metal (the path tracer's glTF metallic; the direct shader ignores
    /// it).
    pub metallic: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            specular: 0.2,
            roughness: 0.5,
            tint: Vec3::ONE,
            metallic: 0.0,
        }
    }
}

/// An object placed in a scene.
#[derive(Debug, Clone)]
pub struct PlacedObject {
    /// Index into the run's model list ([`crate::library::ModelLibrary`]).
    pub model: usize,
    /// Model-to-world pose (mm).
    pub pose: Pose,
    /// Annotated targets get ground truth; distractors only occlude.
    pub annotated: bool,
    pub material: Material,
}

/// Scene geometry that is not an object model: the support surface and walls, made per scene
/// (with their random textures).
#[derive(Debug, Clone)]
pub struct Surface {
    /// Mesh in world coordinates (mm).
    pub mesh: Arc<Mesh>,
    pub material: Material,
}

/// Shape of a light source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightShape {
    Point,
    /// A square emitter of side `size_mm`, facing along `normal` (soft shadows).
    Area {
        size_mm: f32,
        normal: Vec3,
    },
}

/// A light source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    pub position_mm: Vec3,
    /// Linear RGB colour, components 0..1.
    pub colour: Vec3,
    /// Relative intensity: 1 lights a white surface facing it at 1 m to full brightness
    /// (falls off with the inverse square of distance).
    pub intensity: f32,
    pub shape: LightShape,
}

/// One camera view of a scene with its lighting.
#[derive(Debug, Clone)]
pub struct View {
    pub camera: Camera,
    pub lights: Vec<Light>,
    /// Linear RGB ambient term.
    pub ambient: Vec3,
}

/// A composed scene: objects at rest, environment, and the views to render.
#[derive(Debug, Clone)]
pub struct SceneLayout {
    pub objects: Vec<PlacedObject>,
    pub surfaces: Vec<Surface>,
    pub views: Vec<View>,
}

/// One instance as the shader sees it; the tracer's instance index `i` is `instances[i]`.
/// Objects come first in [`SceneLayout::objects`] order, then the surfaces.
#[derive(Debug, Clone, Copy)]
pub struct ShadingInstance<'a> {
    pub mesh: &'a Mesh,
    pub model_to_world: Affine3A,
    pub material: Material,
}

/// That `instances` describe the instances of `accel` one for one, as every shader needs.
pub fn check_shading_instances(
    instances: &[ShadingInstance],
    accel: &crate::accel::SceneAccel,
) -> scenes::Result<()> {
    if instances.len() == accel.instances().len() {
        Ok(())
    } else {
        Err(scenes::Error::Invalid(format!(
            "{} shading instances for a scene of {} instances",
            instances.len(),
            accel.instances().len()
        )))
    }
}
