//! Bottom level: the BVH of one mesh in its model frame.

use std::time::Duration;

use glam::{Vec2, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;
use scenes::Mesh;

use super::packet::{self, LANES, NO_PRIM, Query, RayPacket};

/// A mesh's BVH with its triangles stored in BVH order, so the traversal's primitive id
/// indexes them directly.
pub struct Blas {
    bvh: Bvh2,
    triangles: Vec<RtTriangle>,
    /// BVH order -> triangle index in the source mesh.
    mesh_triangle: Vec<u32>,
    bounds: obvhs::aabb::Aabb,
    /// Tree depth; packets need it within the fixed stack.
    depth: usize,
}

/// A hit in a mesh's model frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalHit {
    /// Ray parameter; with the camera's z = 1 ray directions this is z-depth in mm.
    pub t: f32,
    /// Triangle index in the source mesh.
    pub triangle: u32,
    /// Barycentric weights of vertices 1 and 2 (vertex 0 gets `1 - u - v`).
    pub uv: Vec2,
}

/// `medium_build` with 4x its reinsertion passes: a slightly better tree (packet traversal
/// about 5-10 % faster on clutter frames) for a build that runs once per mesh per run.
fn blas_params() -> BvhBuildParams {
    BvhBuildParams {
        reinsertion_batch_ratio: 0.2,
        ..BvhBuildParams::medium_build()
    }
}

impl Blas {
    /// Builds the BVH of `mesh` (positions in mm). `medium_build` is the best trade-off between
    /// build time and traversal speed on YCB-sized meshes; see [`blas_params`].
    pub fn build(mesh: &Mesh) -> Blas {
        let tris: Vec<Triangle> = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| Vec3A::from(mesh.positions[i as usize]));
                Triangle {
                    v0: a,
                    v1: b,
                    v2: c,
                }
            })
            .collect();
        // No spatial pre-splits (medium_build has none), so primitive_indices is a permutation.
        let bvh = build_bvh2_from_tris(&tris, blas_params(), &mut Duration::default());
        let triangles = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&tris[i as usize]))
            .collect();
        let mesh_triangle = bvh.primitive_indices.clone();
        let bounds = tris
            .iter()
            .fold(obvhs::aabb::Aabb::empty(), |b, t| b.union(&t.aabb()));
        let depth = packet::tree_depth(&bvh.nodes);
        Blas {
            bvh,
            triangles,
            mesh_triangle,
            bounds,
            depth,
        }
    }

    /// The tree and its triangles in BVH order, as the packet kernel reads them.
    #[cfg(test)]
    pub(super) fn parts(&self) -> (&[obvhs::bvh2::node::Bvh2Node], &[RtTriangle]) {
        (&self.bvh.nodes, &self.triangles)
    }

    /// Bounding box in the model frame (mm).
    pub fn bounds(&self) -> obvhs::aabb::Aabb {
        self.bounds
    }

    /// The mesh's triangles in the model frame with their index in the mesh.
    pub fn model_triangles(&self) -> impl Iterator<Item = (u32, Triangle)> + '_ {
        self.triangles
            .iter()
            .zip(&self.mesh_triangle)
            .map(|(t, &i)| {
                (
                    i,
                    Triangle {
                        v0: t.v0,
                        v1: t.v0 - t.e1,
                        v2: t.v0 + t.e2,
                    },
                )
            })
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Closest hit along `ray` (model frame) within `[ray.tmin, ray.tmax]`.
    pub fn closest(&self, ray: &Ray) -> Option<LocalHit> {
        let mut hit = RayHit::none();
        if !self
            .bvh
            .ray_traverse(*ray, &mut hit, |r, id| self.triangles[id].intersect(r))
        {
            return None;
        }
        let id = hit.primitive_id as usize;
        Some(LocalHit {
            t: hit.t,
            triangle: self.mesh_triangle[id],
            uv: self.triangles[id].compute_barycentric(ray),
        })
    }

    /// Whether anything lies along `ray` within `[ray.tmin, ray.tmax]` (shadow queries).
    pub fn occluded(&self, ray: &Ray) -> bool {
        !self
            .bvh
            .ray_traverse_miss(*ray, |r, id| self.triangles[id].intersect(r))
    }

    /// [`Blas::closest`] for every active lane of `packet` (model frame), in one traversal.
    pub fn closest_packet(&self, packet: &RayPacket) -> [Option<LocalHit>; LANES] {
        let mut out = [None; LANES];
        if self.depth > packet::MAX_STACK {
            for (i, o) in out.iter_mut().enumerate() {
                *o = if packet.active[i] {
                    self.closest(&packet.ray(i))
                } else {
                    None
                };
            }
            return out;
        }
        let (prim, t) = packet::traverse(&self.bvh.nodes, &self.triangles, packet, Query::Closest);
        for i in 0..LANES {
            if prim[i] != NO_PRIM {
                let id = prim[i] as usize;
                out[i] = Some(LocalHit {
                    t: t[i],
                    triangle: self.mesh_triangle[id],
                    uv: self.triangles[id].compute_barycentric(&packet.ray(i)),
                });
            }
        }
        out
    }

    /// [`Blas::occluded`] for every active lane of `packet` (model frame); inactive lanes
    /// report false.
    pub fn occluded_packet(&self, packet: &RayPacket) -> [bool; LANES] {
        if self.depth > packet::MAX_STACK {
            let mut out = [false; LANES];
            for (i, o) in out.iter_mut().enumerate() {
                *o = packet.active[i] && self.occluded(&packet.ray(i));
            }
            return out;
        }
        let (prim, _) = packet::traverse(&self.bvh.nodes, &self.triangles, packet, Query::Any);
        prim.map(|p| p != NO_PRIM)
    }
}
