//! One 4-wide BVH ([`Bvh4`]) over every triangle of a scene in world coordinates, for rays
//! that go alone (the path tracer's continuation and shadow rays). Objects dropped in a pile have
//! overlapping boxes, so a two-level traversal enters several meshes' trees for one ray; one
//! tree over the world's triangles separates them by the surface area heuristic instead.
//! Built once per scene from the meshes' BVHs and the instances' rigid transforms (about
//! 0.1 s for 170k triangles on 2 cores, once for all of a scene's views).

use glam::Vec2;
use obvhs::BvhBuildParams;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle;

use super::bvh4::Bvh4;
use super::{Hit, SceneAccel};

/// The most triangles a leaf of the world's tree holds: one full block of four traces the
/// `ycbv_pbr` bench view faster than leaves of one to three.
const LEAF_TRIANGLES: u32 = 4;

/// The scene's triangles in world coordinates (mm) under one 4-wide tree.
pub struct WorldBvh {
    bvh: Bvh4,
    /// In the tree's order: (instance, triangle in the instance's mesh).
    owners: Vec<(u32, u32)>,
    instances: usize,
}

impl WorldBvh {
    /// The tree over every instance of `accel`, each triangle placed by its instance's
    /// transform; hits name the instance and the mesh triangle as [`SceneAccel`]'s do.
    pub fn build(accel: &SceneAccel) -> WorldBvh {
        let mut tris = Vec::new();
        let mut owners = Vec::new();
        for (i, inst) in accel.instances().iter().enumerate() {
            for (mesh_triangle, t) in accel.blas_of(i).model_triangles() {
                tris.push(Triangle {
                    v0: inst.model_to_world.transform_point3a(t.v0),
                    v1: inst.model_to_world.transform_point3a(t.v1),
                    v2: inst.model_to_world.transform_point3a(t.v2),
                });
                owners.push((i as u32, mesh_triangle));
            }
        }
        // medium_build without spatial splits (the tree's order stays a permutation), up to
        // LEAF_TRIANGLES triangles a leaf.
        let params = BvhBuildParams {
            max_prims_per_leaf: LEAF_TRIANGLES,
            ..BvhBuildParams::medium_build()
        };
        let bvh = Bvh4::build(&tris, params);
        let owners = bvh.order().iter().map(|&i| owners[i as usize]).collect();
        WorldBvh {
            bvh,
            owners,
            instances: accel.instances().len(),
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.bvh.triangle_count()
    }

    /// Instances the tree was built over.
    pub fn instance_count(&self) -> usize {
        self.instances
    }

    /// Closest hit along `ray` (world frame) with its `t` in `[ray.tmin, ray.tmax)`.
    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        let (id, t) = self.bvh.closest(ray)?;
        let (instance, triangle) = self.owners[id as usize];
        let uv: Vec2 = self.bvh.triangle(id as usize).compute_barycentric(ray);
        Some(Hit {
            t,
            instance,
            triangle,
            uv,
        })
    }

    /// Whether anything lies along `ray` with its `t` in `[ray.tmin, ray.tmax)`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.bvh.occluded(ray)
    }
}
