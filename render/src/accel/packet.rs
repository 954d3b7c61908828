//! Ray packets: up to [`LANES`] coherent rays traversing one mesh's BVH together.
//!
//! Camera rays through an 8x2 pixel block (and shadow rays of neighbouring pixels towards
//! one light) visit nearly the same BVH nodes. Walking the tree once per packet shares each
//! node's fetch, ordering and loop overhead across the lanes, and the lane loops below
//! compile to SIMD. The arithmetic per lane is the one `obvhs` uses for a single ray (its
//! slab test and `RtTriangle::intersect`), operation for operation, so a packet finds the same
//! closest `t` a single ray does; only the order in which equal-`t` triangles (a shared edge)
//! are met can differ.

// Lane loops index several arrays in step: that is the form LLVM turns into SIMD.
#![allow(clippy::needless_range_loop)]

use glam::{Affine3A, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;

/// Pixels per packet row and rows per packet for camera rays: a block of the image.
pub const PACKET_COLS: u32 = 8;
pub const PACKET_ROWS: u32 = 2;

/// Rays per packet.
pub const LANES: usize = (PACKET_COLS * PACKET_ROWS) as usize;

/// The pixel blocks of one band of `band_rows` image rows from row `v0` of an image `width`
/// wide: per block its first column and its pixels `(u, v)`, row by row, at most [`LANES`]
/// of them. Renderers that trace a block's rays as one packet walk the image this way.
pub fn band_blocks(
    width: u32,
    v0: u32,
    band_rows: u32,
) -> impl Iterator<Item = (u32, impl Iterator<Item = (u32, u32)>)> {
    (0..width).step_by(PACKET_COLS as usize).map(move |u0| {
        let cols = PACKET_COLS.min(width - u0);
        let pixels = (0..band_rows).flat_map(move |dv| (0..cols).map(move |du| (u0 + du, v0 + dv)));
        (u0, pixels)
    })
}

/// Deepest tree the fixed traversal stack handles; deeper BLASes trace single rays.
pub const MAX_STACK: usize = 96;

/// No primitive hit in this lane.
pub const NO_PRIM: u32 = u32::MAX;

type Lanes = [f32; LANES];

/// Up to [`LANES`] rays in structure-of-arrays form (one array per coordinate, as the
/// kernels read them). Inactive lanes never hit anything.
#[derive(Debug, Clone, Copy)]
pub struct RayPacket {
    o: [Lanes; 3],
    d: [Lanes; 3],
    /// obvhs's `safe_inverse` of `d`, per axis.
    inv: [Lanes; 3],
    tmin: Lanes,
    /// Each lane's far end (ray parameter); callers shorten it to a hit found so far.
    pub tmax: Lanes,
    /// Which lanes carry a ray.
    pub active: [bool; LANES],
}

impl RayPacket {
    /// A packet of `rays` (at most [`LANES`]); missing lanes are inactive.
    pub fn new(rays: &[Ray]) -> RayPacket {
        assert!(rays.len() <= LANES, "a packet holds at most {LANES} rays");
        let mut p = RayPacket {
            o: [[0.0; LANES]; 3],
            d: [[0.0; LANES]; 3],
            inv: [[0.0; LANES]; 3],
            tmin: [0.0; LANES],
            tmax: [0.0; LANES],
            active: [false; LANES],
        };
        // Idle lanes look along +z, like obvhs's default ray, so they hold no NaN.
        p.d[2] = [1.0; LANES];
        p.inv[2] = [1.0; LANES];
        for (i, r) in rays.iter().enumerate() {
            for a in 0..3 {
                p.o[a][i] = r.origin[a];
                p.d[a][i] = r.direction[a];
                p.inv[a][i] = r.inv_direction[a];
            }
            p.tmin[i] = r.tmin;
            p.tmax[i] = r.tmax;
            p.active[i] = true;
        }
        p
    }

    /// Lane `i` as a single ray.
    pub fn ray(&self, i: usize) -> Ray {
        Ray {
            origin: Vec3A::new(self.o[0][i], self.o[1][i], self.o[2][i]),
            direction: Vec3A::new(self.d[0][i], self.d[1][i], self.d[2][i]),
            inv_direction: Vec3A::new(self.inv[0][i], self.inv[1][i], self.inv[2][i]),
            tmin: self.tmin[i],
            tmax: self.tmax[i],
        }
    }

    /// The same rays under a rigid transform. Every lane is computed as glam transforms a
    /// single ray's origin and direction and obvhs inverts the direction, operation for
    /// operation, so each lane equals its single-ray counterpart bit for bit.
    pub fn transformed(&self, m: &Affine3A) -> RayPacket {
        pulp::Arch::new().dispatch(Transform { packet: self, m })
    }

    #[inline(always)]
    fn transformed_generic(&self, m: &Affine3A) -> RayPacket {
        let mut out = RayPacket {
            o: [[0.0; LANES]; 3],
            d: [[0.0; LANES]; 3],
            inv: [[0.0; LANES]; 3],
            tmin: self.tmin,
            tmax: self.tmax,
            active: self.active,
        };
        let (x, y, z, t) = (
            m.matrix3.x_axis,
            m.matrix3.y_axis,
            m.matrix3.z_axis,
            m.translation,
        );
        for a in 0..3 {
            for i in 0..LANES {
                // glam: x_axis * v.x + y_axis * v.y + z_axis * v.z (+ translation).
                out.o[a][i] =
                    x[a] * self.o[0][i] + y[a] * self.o[1][i] + z[a] * self.o[2][i] + t[a];
                let d = x[a] * self.d[0][i] + y[a] * self.d[1][i] + z[a] * self.d[2][i];
                out.d[a][i] = d;
                // obvhs's safe_inverse.
                out.inv[a][i] = if d.abs() <= f32::EPSILON {
                    d.signum() / f32::EPSILON
                } else {
                    1.0 / d
                };
            }
        }
        out
    }

    /// obvhs's slab test in every lane against the far ends `tmax`: each lane's entry
    /// distance, infinity where it misses (an idle lane's `tmax` of minus infinity makes it
    /// miss everything), and the nearest entry of all (infinity when none enters).
    #[inline(always)]
    fn enter(&self, node: &Bvh2Node, tmax: &Lanes) -> (Lanes, f32) {
        self.enter_box(node.aabb().min, node.aabb().max, tmax)
    }

    /// Which active lanes enter `aabb` before their `tmax` (obvhs's `Aabb::intersect_ray`
    /// test, lane by lane).
    pub fn entering(&self, aabb: &Aabb) -> [bool; LANES] {
        let mut tmax = self.tmax;
        for i in 0..LANES {
            tmax[i] = if self.active[i] {
                tmax[i]
            } else {
                f32::NEG_INFINITY
            };
        }
        let (entry, _) = self.enter_box(aabb.min, aabb.max, &tmax);
        entry.map(|t| t != f32::INFINITY)
    }

    #[inline(always)]
    fn enter_box(&self, lo: Vec3A, hi: Vec3A, tmax: &Lanes) -> (Lanes, f32) {
        let mut near = [f32::NEG_INFINITY; LANES];
        let mut far = [f32::INFINITY; LANES];
        // Axis-outer, lane-inner: each line is one SIMD operation over the lanes.
        for a in 0..3 {
            let (lo, hi, o, inv) = (lo[a], hi[a], &self.o[a], &self.inv[a]);
            for i in 0..LANES {
                let t1 = (lo - o[i]) * inv[i];
                let t2 = (hi - o[i]) * inv[i];
                let (mn, mx) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                near[i] = if mn > near[i] { mn } else { near[i] };
                far[i] = if mx < far[i] { mx } else { far[i] };
            }
        }
        let mut entry = [f32::INFINITY; LANES];
        for i in 0..LANES {
            let hit = (far[i] >= near[i]) & (far[i] >= 0.0) & (near[i] < tmax[i]);
            entry[i] = if hit { near[i] } else { f32::INFINITY };
        }
        (entry, lane_min(&entry))
    }

    /// `RtTriangle::intersect` in every lane against `tmax`: the hit's `t`, or infinity.
    #[inline(always)]
    fn intersect(&self, tri: &RtTriangle, tmax: &Lanes) -> Lanes {
        let mut out = [f32::INFINITY; LANES];
        for (i, out) in out.iter_mut().enumerate() {
            let c = [
                tri.v0.x - self.o[0][i],
                tri.v0.y - self.o[1][i],
                tri.v0.z - self.o[2][i],
            ];
            let d = [self.d[0][i], self.d[1][i], self.d[2][i]];
            // r = d x c, as glam computes a cross product.
            let r = [
                d[1] * c[2] - d[2] * c[1],
                d[2] * c[0] - d[0] * c[2],
                d[0] * c[1] - d[1] * c[0],
            ];
            let inv_det = 1.0 / (tri.ng.x * d[0] + tri.ng.y * d[1] + tri.ng.z * d[2]);
            let u = (r[0] * tri.e2.x + r[1] * tri.e2.y + r[2] * tri.e2.z) * inv_det;
            let v = (r[0] * tri.e1.x + r[1] * tri.e1.y + r[2] * tri.e1.z) * inv_det;
            let w = 1.0 - u - v;
            let signs = u.to_bits() | v.to_bits() | w.to_bits();
            let t = (tri.ng.x * c[0] + tri.ng.y * c[1] + tri.ng.z * c[2]) * inv_det;
            let valid = (inv_det != 0.0)
                & (signs & 0x8000_0000 == 0)
                & (t >= self.tmin[i])
                & (t <= tmax[i]);
            *out = if valid { t } else { f32::INFINITY };
        }
        out
    }
}

/// The smallest lane, by halving (a short dependency chain of SIMD minima).
#[inline(always)]
fn lane_min(x: &Lanes) -> f32 {
    const _: () = assert!(LANES.is_power_of_two());
    let mut m = *x;
    let mut n = LANES;
    while n > 1 {
        n /= 2;
        for i in 0..n {
            m[i] = if m[i + n] < m[i] { m[i + n] } else { m[i] };
        }
    }
    m[0]
}

/// What a traversal looks for.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Query {
    /// The closest hit of every lane.
    Closest,
    /// Whether each lane hits anything (shadow rays, silhouettes).
    Any,
}

/// Traverses `nodes` (a BVH2 whose leaves index `triangles` directly) with `packet`.
/// Returns the primitive hit per lane ([`NO_PRIM`] for none) and the lanes' final `tmax`
/// (the hit's `t` for a closest query). The tree must be at most [`MAX_STACK`] deep.
pub fn traverse(
    nodes: &[Bvh2Node],
    triangles: &[RtTriangle],
    packet: &RayPacket,
    query: Query,
) -> ([u32; LANES], Lanes) {
    pulp::Arch::new().dispatch(Traversal {
        nodes,
        triangles,
        packet,
        query,
    })
}

/// The traversal as `pulp` dispatches it: compiled once per instruction set (AVX-512 or AVX2
/// where the CPU has them) and chosen at run time. Every instruction set runs the same IEEE
/// operations (no contraction into fused multiply-adds), so the results are the same bits on
/// any CPU.
struct Traversal<'a> {
    nodes: &'a [Bvh2Node],
    triangles: &'a [RtTriangle],
    packet: &'a RayPacket,
    query: Query,
}

/// [`RayPacket::transformed`] as `pulp` dispatches it.
struct Transform<'a> {
    packet: &'a RayPacket,
    m: &'a Affine3A,
}

impl pulp::WithSimd for Transform<'_> {
    type Output = RayPacket;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        self.packet.transformed_generic(self.m)
    }
}

impl pulp::WithSimd for Traversal<'_> {
    type Output = ([u32; LANES], Lanes);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        traverse_generic(self.nodes, self.triangles, self.packet, self.query)
    }
}

#[inline(always)]
fn traverse_generic(
    nodes: &[Bvh2Node],
    triangles: &[RtTriangle],
    p: &RayPacket,
    query: Query,
) -> ([u32; LANES], Lanes) {
    // Idle lanes (and, in an any-hit query, lanes already blocked) get a far end of minus
    // infinity: no box or triangle test passes then, so no lane mask is needed.
    let mut tmax = [0.0f32; LANES];
    for i in 0..LANES {
        tmax[i] = if p.active[i] {
            p.tmax[i]
        } else {
            f32::NEG_INFINITY
        };
    }
    let mut prim = [NO_PRIM; LANES];
    let Some(root) = nodes.first() else {
        return (prim, tmax);
    };
    let (root_entry, root_t) = p.enter(root, &tmax);
    if root_t == f32::INFINITY {
        return (prim, tmax);
    }
    if root.is_leaf() {
        leaf(p, &mut tmax, &mut prim, triangles, root, &root_entry, query);
        return (prim, tmax);
    }
    let mut stack = [0u32; MAX_STACK];
    let mut depth = 0usize;
    let mut pair = root.first_index as usize;
    loop {
        let (mut near, mut far) = (&nodes[pair], &nodes[pair + 1]);
        let (mut near_entry, mut near_t) = p.enter(near, &tmax);
        let (mut far_entry, mut far_t) = p.enter(far, &tmax);
        if far_t < near_t {
            std::mem::swap(&mut near, &mut far);
            std::mem::swap(&mut near_entry, &mut far_entry);
            std::mem::swap(&mut near_t, &mut far_t);
        }
        let mut go_near = near_t != f32::INFINITY;
        let mut go_far = far_t != f32::INFINITY;
        if go_near && near.is_leaf() {
            if !leaf(p, &mut tmax, &mut prim, triangles, near, &near_entry, query) {
                break;
            }
            go_near = false;
        }
        if go_far && far.is_leaf() {
            if !leaf(p, &mut tmax, &mut prim, triangles, far, &far_entry, query) {
                break;
            }
            go_far = false;
        }
        match (go_near, go_far) {
            (true, true) => {
                stack[depth] = far.first_index;
                depth += 1;
                pair = near.first_index as usize;
            }
            (true, false) => pair = near.first_index as usize,
            (false, true) => pair = far.first_index as usize,
            (false, false) => {
                if depth == 0 {
                    break;
                }
                depth -= 1;
                pair = stack[depth] as usize;
            }
        }
    }
    (prim, tmax)
}

/// Tests a leaf's triangles in the lanes that entered its box (`entry` finite). Returns
/// false once no lane is left looking (any-hit queries).
#[inline(always)]
fn leaf(
    p: &RayPacket,
    tmax: &mut Lanes,
    prim: &mut [u32; LANES],
    triangles: &[RtTriangle],
    node: &Bvh2Node,
    entry: &Lanes,
    query: Query,
) -> bool {
    for id in node.first_index..node.first_index + node.prim_count {
        let t = p.intersect(&triangles[id as usize], tmax);
        for i in 0..LANES {
            let take = (entry[i] != f32::INFINITY) & (t[i] < tmax[i]);
            prim[i] = if take { id } else { prim[i] };
            let done = if query == Query::Any {
                f32::NEG_INFINITY
            } else {
                t[i]
            };
            tmax[i] = if take { done } else { tmax[i] };
        }
    }
    query == Query::Closest || tmax.iter().any(|&t| t != f32::NEG_INFINITY)
}

/// The depth of the deepest leaf below `nodes[0]` (1 for a lone leaf, 0 when empty).
pub fn tree_depth(nodes: &[Bvh2Node]) -> usize {
    let mut deepest = 0;
    let mut todo = vec![(0usize, 1usize)];
    while let Some((i, d)) = todo.pop() {
        let Some(n) = nodes.get(i) else { continue };
        deepest = deepest.max(d);
        if !n.is_leaf() {
            todo.push((n.first_index as usize, d + 1));
            todo.push((n.first_index as usize + 1, d + 1));
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The AVX-512 or AVX2 build (what `traverse` dispatches to on this CPU) and the baseline
    /// build of the same kernel agree to the bit, so a dataset does not depend on the CPU it is
    /// made on.
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let mesh = scenes::procedural::builtin_shape("clamp")
            .expect("built in")
            .mesh;
        let blas = super::super::Blas::build(&mesh);
        let (nodes, rt) = blas.parts();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let m = Affine3A::from_rotation_translation(
            glam::Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 2.0),
            glam::Vec3::new(12.5, -40.0, 7.25),
        );
        let mut hits = 0;
        for _ in 0..300 {
            let rays: Vec<Ray> = (0..LANES - rng.random_range(0..3))
                .map(|_| {
                    let o = Vec3A::new(
                        rng.random_range(-200.0..200.0),
                        rng.random_range(-200.0..200.0),
                        rng.random_range(100.0..300.0),
                    );
                    let to = Vec3A::new(
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-60.0..60.0),
                    );
                    Ray::new(o, to - o, 0.0, f32::INFINITY)
                })
                .collect();
            let world = RayPacket::new(&rays);
            let (fast, baseline) = (world.transformed(&m), world.transformed_generic(&m));
            for a in 0..3 {
                assert_eq!(fast.o[a].map(f32::to_bits), baseline.o[a].map(f32::to_bits));
                assert_eq!(
                    fast.inv[a].map(f32::to_bits),
                    baseline.inv[a].map(f32::to_bits)
                );
            }
            // A lane of the packet is the single ray transformed by glam and obvhs.
            let single = Ray::new(
                m.transform_point3a(rays[0].origin),
                m.transform_vector3a(rays[0].direction),
                0.0,
                f32::INFINITY,
            );
            assert_eq!(fast.ray(0).origin, single.origin);
            assert_eq!(fast.ray(0).inv_direction, single.inv_direction);
            for query in [Query::Closest, Query::Any] {
                let (p1, t1) = traverse(nodes, rt, &fast, query);
                let (p2, t2) = traverse_generic(nodes, rt, &fast, query);
                assert_eq!(p1, p2);
                assert_eq!(t1.map(f32::to_bits), t2.map(f32::to_bits));
                hits += p1.iter().filter(|&&p| p != NO_PRIM).count();
            }
        }
        assert!(hits > 500, "{hits} hits");
    }
}
