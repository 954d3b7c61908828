//! Ray packets: up to [`LANES`] coherent rays traversing one mesh's BVH together.
//!
//! Camera rays through an 8x2 pixel block (and shadow rays of neighbouring pixels towards
//! one light) visit nearly the same BVH nodes. Walking the tree once per packet shares each
//! node's fetch, ordering and loop overhead across the lanes, and the lane loops below
//! compile to SIMD. The arithmetic per lane is the one `obvhs` uses for a single ray (its
//! slab test and `RtTriangle::intersect`), operation for operation, so a packet finds the same
//! closest `t` a single ray does; only the order in which equal-`t` triangles (a shared edge)
//! are met can differ.

use glam::{Affine3A, Vec3A};
use obvhs::bvh2::node::Bvh2Node;
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;

/// Pixels per packet row and rows per packet for camera rays: a block of the image.
pub const PACKET_COLS: u32 = 8;
pub const PACKET_ROWS: u32 = 2;

/// Rays per packet.
pub const LANES: usize = (PACKET_COLS * PACKET_ROWS) as usize;

/// Deepest tree the fixed traversal stack handles; deeper BLASes trace single rays.
pub const MAX_STACK: usize = 96;

/// No primitive hit in this lane.
pub const NO_PRIM: u32 = u32::MAX;

type Lanes = [f32; LANES];

/// Up to [`LANES`] rays in structure-of-arrays form. Inactive lanes never hit anything.
#[derive(Debug, Clone, Copy)]
pub struct RayPacket {
    pub rays: [Ray; LANES],
    /// Which lanes carry a ray.
    pub active: [bool; LANES],
}

impl RayPacket {
    /// A packet of `rays` (at most [`LANES`]); missing lanes are inactive.
    pub fn new(rays: &[Ray]) -> RayPacket {
        assert!(rays.len() <= LANES, "a packet holds at most {LANES} rays");
        let filler = Ray::new(Vec3A::ZERO, Vec3A::Z, 0.0, f32::INFINITY);
        let mut p = RayPacket {
            rays: [filler; LANES],
            active: [false; LANES],
        };
        for (i, r) in rays.iter().enumerate() {
            p.rays[i] = *r;
            p.active[i] = true;
        }
        p
    }

    /// The same rays under a rigid transform, computed exactly as a single ray's change of
    /// frame is (so each lane equals its single-ray counterpart bit for bit).
    pub fn transformed(&self, m: &Affine3A) -> RayPacket {
        let mut out = *self;
        for (o, r) in out.rays.iter_mut().zip(&self.rays) {
            *o = Ray::new(
                m.transform_point3a(r.origin),
                m.transform_vector3a(r.direction),
                r.tmin,
                r.tmax,
            );
        }
        out
    }
}

/// The packet in the form the kernels read: one array per coordinate.
struct Soa {
    o: [Lanes; 3],
    d: [Lanes; 3],
    inv: [Lanes; 3],
    tmin: Lanes,
    tmax: Lanes,
    /// Lanes still looking: active and, for any-hit queries, not yet blocked.
    live: [bool; LANES],
}

impl Soa {
    fn new(p: &RayPacket) -> Soa {
        let mut s = Soa {
            o: [[0.0; LANES]; 3],
            d: [[0.0; LANES]; 3],
            inv: [[0.0; LANES]; 3],
            tmin: [0.0; LANES],
            tmax: [0.0; LANES],
            live: p.active,
        };
        for (i, r) in p.rays.iter().enumerate() {
            for a in 0..3 {
                s.o[a][i] = r.origin[a];
                s.d[a][i] = r.direction[a];
                s.inv[a][i] = r.inv_direction[a];
            }
            s.tmin[i] = r.tmin;
            s.tmax[i] = r.tmax;
        }
        s
    }

    /// obvhs's slab test in every lane: which live lanes enter the box before their `tmax`,
    /// and the nearest entry among them (infinity when none does).
    #[inline(always)]
    fn enter(&self, node: &Bvh2Node) -> (u32, f32) {
        let (lo, hi) = (node.aabb().min, node.aabb().max);
        let mut near = [0.0f32; LANES];
        let mut far = [0.0f32; LANES];
        for i in 0..LANES {
            let mut n = f32::NEG_INFINITY;
            let mut f = f32::INFINITY;
            for a in 0..3 {
                let t1 = (lo[a] - self.o[a][i]) * self.inv[a][i];
                let t2 = (hi[a] - self.o[a][i]) * self.inv[a][i];
                let (mn, mx) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                n = if mn > n { mn } else { n };
                f = if mx < f { mx } else { f };
            }
            near[i] = n;
            far[i] = f;
        }
        let mut mask = 0u32;
        let mut nearest = f32::INFINITY;
        for i in 0..LANES {
            let hit = self.live[i] && far[i] >= near[i] && far[i] >= 0.0 && near[i] < self.tmax[i];
            mask |= (hit as u32) << i;
            if hit && near[i] < nearest {
                nearest = near[i];
            }
        }
        (mask, nearest)
    }

    /// `RtTriangle::intersect` in every lane: the hit's `t`, or infinity.
    #[inline(always)]
    fn intersect(&self, tri: &RtTriangle) -> Lanes {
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
            let valid = inv_det != 0.0
                && signs & 0x8000_0000 == 0
                && t >= self.tmin[i]
                && t <= self.tmax[i];
            *out = if valid { t } else { f32::INFINITY };
        }
        out
    }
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

/// The traversal as `pulp` dispatches it: compiled once per instruction set (AVX2 where the
/// CPU has it) and chosen at run time. Every instruction set runs the same IEEE operations
/// (no contraction into fused multiply-adds), so the results are the same bits on any CPU.
struct Traversal<'a> {
    nodes: &'a [Bvh2Node],
    triangles: &'a [RtTriangle],
    packet: &'a RayPacket,
    query: Query,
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
    packet: &RayPacket,
    query: Query,
) -> ([u32; LANES], Lanes) {
    let mut s = Soa::new(packet);
    let mut prim = [NO_PRIM; LANES];
    let Some(root) = nodes.first() else {
        return (prim, s.tmax);
    };
    let (root_mask, _) = s.enter(root);
    if root_mask == 0 {
        return (prim, s.tmax);
    }
    if root.is_leaf() {
        leaf(&mut s, &mut prim, triangles, root, root_mask, query);
        return (prim, s.tmax);
    }
    let mut stack = [0u32; MAX_STACK];
    let mut depth = 0usize;
    let mut pair = root.first_index as usize;
    loop {
        let (mut near, mut far) = (&nodes[pair], &nodes[pair + 1]);
        let (mut near_mask, near_t) = s.enter(near);
        let (mut far_mask, far_t) = s.enter(far);
        if far_t < near_t {
            std::mem::swap(&mut near, &mut far);
            std::mem::swap(&mut near_mask, &mut far_mask);
        }
        if near_mask != 0 && near.is_leaf() {
            if !leaf(&mut s, &mut prim, triangles, near, near_mask, query) {
                break;
            }
            near_mask = 0;
        }
        if far_mask != 0 && far.is_leaf() {
            if !leaf(&mut s, &mut prim, triangles, far, far_mask, query) {
                break;
            }
            far_mask = 0;
        }
        match (near_mask != 0, far_mask != 0) {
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
    (prim, s.tmax)
}

/// Tests a leaf's triangles in the lanes of `mask`; false once no lane is left looking.
#[inline(always)]
fn leaf(
    s: &mut Soa,
    prim: &mut [u32; LANES],
    triangles: &[RtTriangle],
    node: &Bvh2Node,
    mask: u32,
    query: Query,
) -> bool {
    for id in node.first_index..node.first_index + node.prim_count {
        let t = s.intersect(&triangles[id as usize]);
        for i in 0..LANES {
            if mask & (1 << i) != 0 && s.live[i] && t[i] < s.tmax[i] {
                prim[i] = id;
                s.tmax[i] = t[i];
                if query == Query::Any {
                    s.live[i] = false;
                }
            }
        }
    }
    s.live.iter().any(|&l| l)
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
