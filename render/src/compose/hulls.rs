//! Per-model convex hulls, computed once per run: the collision shape of physics placement,
//! the overlap and clearance tests, and the source of stable resting poses.
//!
//! A hull is conservative for the tests that matter: hulls that do not overlap enclose meshes
//! that do not overlap, and the hull's lowest point is a mesh vertex, so an object whose hull
//! rests on the support touches it. It is not exact for stacking: an object can rest on the
//! hull over a concavity (a bowl's opening, a mug's handle), as with BlenderProc's convex
//! colliders.

use glam::{DMat3, DQuat, DVec3, Vec3};
use rapier3d::parry;
use rapier3d::parry::shape::SharedShape;
use scenes::{Error, Pose, Result};

use crate::library::ModelLibrary;

use super::resting::{StablePose, stable_poses};

/// The convex hull of one model (model frame, mm) and what is derived from it.
#[derive(Clone)]
pub struct ModelHull {
    /// Hull vertices (a subset of the mesh's vertices).
    pub vertices: Vec<Vec3>,
    /// Hull triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// The hull as a parry/rapier shape (a convex polyhedron), shared by every collider.
    pub shape: SharedShape,
    /// Centre of mass of the solid hull (uniform density), model frame.
    pub centre_of_mass: DVec3,
    /// Largest distance of a hull vertex from the centre of mass: a bounding-sphere radius.
    pub radius: f64,
    /// Resting poses on a plane with their probabilities (summing to 1).
    pub stable: Vec<StablePose>,
}

impl ModelHull {
    /// The hull of `positions`; `name` names the model in errors.
    pub fn new(name: &str, positions: &[Vec3]) -> Result<ModelHull> {
        let input: Vec<parry::math::Vector> = positions
            .iter()
            .map(|p| parry::math::Vector::from_array(p.to_array()))
            .collect();
        let flat = || {
            Error::Invalid(format!(
                "model {name:?}: its vertices span no volume, so it has no convex hull to place it by"
            ))
        };
        if positions.len() < 4 || positions.iter().any(|p| !p.is_finite()) {
            return Err(flat());
        }
        let (verts, triangles) =
            parry::transformation::try_convex_hull(&input).map_err(|_| flat())?;
        let vertices: Vec<Vec3> = verts
            .iter()
            .map(|v| Vec3::from_array(v.to_array()))
            .collect();
        let shape = SharedShape::convex_mesh(verts, &triangles).ok_or_else(flat)?;
        let mass = shape.mass_properties(1.0);
        if mass.mass().is_nan() || mass.mass() <= 0.0 {
            return Err(flat());
        }
        let centre_of_mass = Vec3::from_array(mass.local_com.to_array()).as_dvec3();
        let radius = vertices
            .iter()
            .map(|v| v.as_dvec3().distance(centre_of_mass))
            .fold(0.0, f64::max);
        let stable = stable_poses(&vertices, &triangles, centre_of_mass);
        if stable.is_empty() {
            return Err(flat());
        }
        Ok(ModelHull {
            vertices,
            triangles,
            shape,
            centre_of_mass,
            radius,
            stable,
        })
    }
}

/// The hulls of every model of a library, in library order.
pub fn library_hulls(library: &ModelLibrary) -> Result<Vec<ModelHull>> {
    use rayon::prelude::*;
    library
        .models
        .par_iter()
        .map(|m| ModelHull::new(&m.object.name, &m.object.mesh.positions))
        .collect()
}

/// A pose (mm) as parry's f32 isometry.
pub fn to_parry(p: &Pose) -> parry::math::Pose {
    let q = DQuat::from_mat3(&p.r).normalize().as_quat();
    parry::math::Pose::from_parts(
        parry::math::Vector::from_array(p.t_mm.as_vec3().to_array()),
        parry::math::Rotation::from_array(q.to_array()),
    )
}

/// parry's f32 isometry as a pose (mm).
pub fn from_parry(p: &parry::math::Pose) -> Pose {
    let q = glam::Quat::from_array(p.rotation.to_array())
        .as_dquat()
        .normalize();
    let t = Vec3::from_array(p.translation.to_array()).as_dvec3();
    Pose::new(DMat3::from_quat(q), t)
}

/// How deep two placed hulls overlap, mm (0 when they are apart or touch).
pub fn penetration(a: &ModelHull, pa: &Pose, b: &ModelHull, pb: &Pose) -> f64 {
    let centres = pa.transform_point(a.centre_of_mass) - pb.transform_point(b.centre_of_mass);
    if centres.length() > a.radius + b.radius {
        return 0.0;
    }
    match parry::query::contact(&to_parry(pa), &*a.shape, &to_parry(pb), &*b.shape, 0.0) {
        Ok(Some(c)) => (-c.dist as f64).max(0.0),
        _ => 0.0,
    }
}

/// Whether two placed hulls overlap (touching counts as apart).
pub fn overlap(a: &ModelHull, pa: &Pose, b: &ModelHull, pb: &Pose) -> bool {
    let centres = pa.transform_point(a.centre_of_mass) - pb.transform_point(b.centre_of_mass);
    if centres.length() > a.radius + b.radius {
        return false;
    }
    parry::query::intersection_test(&to_parry(pa), &*a.shape, &to_parry(pb), &*b.shape)
        .map_or(true, |i| i.intersecting)
}

/// Distance between two placed hulls, mm (0 when they touch or overlap).
pub fn distance(a: &ModelHull, pa: &Pose, b: &ModelHull, pb: &Pose) -> f64 {
    parry::query::distance(&to_parry(pa), &*a.shape, &to_parry(pb), &*b.shape)
        .map_or(f64::INFINITY, |d| d.distance as f64)
}

/// Distance from a world point to a placed hull, mm (0 inside).
pub fn point_distance(h: &ModelHull, pose: &Pose, point: DVec3) -> f64 {
    let p = parry::math::Vector::from_array(point.as_vec3().to_array());
    h.shape.distance_to_point(&to_parry(pose), p, true) as f64
}

/// Lowest and highest world z of a placed hull, mm.
pub fn z_extent(h: &ModelHull, pose: &Pose) -> (f64, f64) {
    h.vertices
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            let z = pose.transform_point(v.as_dvec3()).z;
            (lo.min(z), hi.max(z))
        })
}
