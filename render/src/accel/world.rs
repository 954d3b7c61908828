//! One 8-wide BVH over every triangle of a scene in world coordinates, for rays that go
//! alone (the path tracer's continuation and shadow rays). Objects dropped in a pile have
//! overlapping boxes, so a two-level traversal enters several meshes' trees for one ray; one
//! tree over the world's triangles separates them by the surface area heuristic instead.
//! Built once per scene from the meshes' BVHs and the instances' rigid transforms (about
//! 0.1 s for 170k triangles on 2 cores, once for all of a scene's views).

use std::time::Duration;

use glam::Vec2;
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;

use super::{Hit, SceneAccel};

/// The scene's triangles in world coordinates (mm) under one 8-wide tree.
pub struct WorldBvh {
    bvh: CwBvh,
    /// In the tree's order.
    triangles: Vec<RtTriangle>,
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
        // medium_build without spatial splits (primitive_indices stays a permutation), up to
        // 3 triangles a leaf: as fast to trace as slow_build's tree on clutter scenes, and
        // half its build time.
        let params = BvhBuildParams {
            max_prims_per_leaf: 3,
            ..BvhBuildParams::medium_build()
        };
        let bvh = build_cwbvh_from_tris(&tris, params, &mut Duration::default());
        let triangles = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&tris[i as usize]))
            .collect();
        let owners = bvh
            .primitive_indices
            .iter()
            .map(|&i| owners[i as usize])
            .collect();
        WorldBvh {
            bvh,
            triangles,
            owners,
            instances: accel.instances().len(),
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Instances the tree was built over.
    pub fn instance_count(&self) -> usize {
        self.instances
    }

    /// Closest hit along `ray` (world frame) within `[ray.tmin, ray.tmax]`.
    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        if self.triangles.is_empty() {
            return None;
        }
        let mut hit = RayHit::none();
        if !self
            .bvh
            .ray_traverse(*ray, &mut hit, |r, id| self.triangles[id].intersect(r))
        {
            return None;
        }
        let id = hit.primitive_id as usize;
        let (instance, triangle) = self.owners[id];
        let uv: Vec2 = self.triangles[id].compute_barycentric(ray);
        Some(Hit {
            t: hit.t,
            instance,
            triangle,
            uv,
        })
    }

    /// Whether anything lies along `ray` within `[ray.tmin, ray.tmax]`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        !self.triangles.is_empty()
            && !self
                .bvh
                .ray_traverse_miss(*ray, |r, id| self.triangles[id].intersect(r))
    }
}
