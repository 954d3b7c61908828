//! A 4-wide BVH for single rays on CPUs: the binary tree `obvhs` builds (SAH, reinsertion),
//! collapsed so that each node holds up to four children's boxes as full-precision f32 in
//! structure-of-arrays order. One ray meets a node's four boxes in one 4-lane SIMD test (SSE2
//! on x86-64, NEON on aarch64, through glam's `Vec4`), with no decompression of quantised
//! boxes, and closest-hit queries visit the nearer children first.
//!
//! A leaf is one block of up to four triangles ([`Tri4`]) met in one 4-lane test, whose
//! `t` equals `obvhs`'s scalar Möller-Trumbore ([`RtTriangle::intersect`]); a hit counts
//! where `t` lies in `[tmin, tmax)` of the ray. Hits name a slot, `4 * block + lane`.

use std::time::Duration;

use glam::Vec4;
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;

use super::tri4::{RayTris, Tri4};

/// A child reference: an inner node's index, or (top bit set) a leaf's block.
type ChildRef = u32;

const LEAF: u32 = 1 << 31;
/// The most triangles a leaf holds: one block.
const MAX_LEAF: u32 = 4;
/// The most triangles a tree may hold: with at most one block per triangle, every slot
/// (`4 * block + lane`) fits a u32 and every block index the 31 bits of a child reference.
pub const MAX_TRIANGLES: usize = 1 << 30;
/// `1 + 2 gamma(3)` with `gamma(n) = n eps / (1 - n eps)`, `eps` half an f32 ulp of 1.
const EXIT_WIDENING: f32 = 1.0 + 2.0 * (3.0 * 5.960_464_5e-8) / (1.0 - 3.0 * 5.960_464_5e-8);
/// Stack entries kept in place; a deeper tree's traversal allocates its stack.
const FIXED_STACK: usize = 64;
/// An unused child slot: its box is empty, so no ray enters it.
const EMPTY: ChildRef = u32::MAX;

/// Four children's boxes, one lane each, and their references.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Node4 {
    min_x: Vec4,
    max_x: Vec4,
    min_y: Vec4,
    max_y: Vec4,
    min_z: Vec4,
    max_z: Vec4,
    child: [ChildRef; 4],
}

impl Node4 {
    fn empty() -> Node4 {
        let (lo, hi) = (Vec4::splat(f32::INFINITY), Vec4::splat(f32::NEG_INFINITY));
        Node4 {
            min_x: lo,
            max_x: hi,
            min_y: lo,
            max_y: hi,
            min_z: lo,
            max_z: hi,
            child: [EMPTY; 4],
        }
    }

    fn set(&mut self, lane: usize, aabb: &Aabb, child: ChildRef) {
        self.min_x[lane] = aabb.min.x;
        self.min_y[lane] = aabb.min.y;
        self.min_z[lane] = aabb.min.z;
        self.max_x[lane] = aabb.max.x;
        self.max_y[lane] = aabb.max.y;
        self.max_z[lane] = aabb.max.z;
        self.child[lane] = child;
    }
}

/// A 4-wide tree over triangles.
pub struct Bvh4 {
    nodes: Vec<Node4>,
    /// What the traversal starts from: the root node, a lone leaf, or [`EMPTY`].
    root: ChildRef,
    /// The leaves' triangles; slot `4 * block + lane` is a lane of a block, the spare lanes
    /// repeating the first.
    blocks: Vec<Tri4>,
    /// Per slot: the triangle's input index.
    order: Vec<u32>,
    /// Input triangles.
    count: usize,
    /// Stack entries a traversal may need: three per level below the root, and the root.
    stack_len: usize,
}

/// A ray's terms for the box test, `t = (plane - origin) * inv` per axis, with the near and
/// far planes swapped on axes the ray runs backwards along.
struct RayBoxes {
    inv: [Vec4; 3],
    origin: [Vec4; 3],
    backwards: [bool; 3],
    tmin: Vec4,
}

impl RayBoxes {
    fn new(ray: &Ray) -> RayBoxes {
        let inv = ray.inv_direction;
        let o = ray.origin;
        RayBoxes {
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            origin: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            backwards: [
                ray.direction.x < 0.0,
                ray.direction.y < 0.0,
                ray.direction.z < 0.0,
            ],
            tmin: Vec4::splat(ray.tmin),
        }
    }

    /// The entry distances of the node's four boxes and the mask of those the ray meets
    /// before `tmax`.
    #[inline(always)]
    fn test(&self, node: &Node4, tmax: f32) -> (Vec4, u32) {
        let axis = |lo: Vec4, hi: Vec4, a: usize| {
            let (near, far) = if self.backwards[a] {
                (hi, lo)
            } else {
                (lo, hi)
            };
            (
                (near - self.origin[a]) * self.inv[a],
                (far - self.origin[a]) * self.inv[a],
            )
        };
        let (nx, fx) = axis(node.min_x, node.max_x, 0);
        let (ny, fy) = axis(node.min_y, node.max_y, 1);
        let (nz, fz) = axis(node.min_z, node.max_z, 2);
        let enter = nx.max(ny).max(nz.max(self.tmin));
        // The exit widened by the rounding of the three operations behind it (pbrt's
        // 1 + 2 gamma(3)), so that a triangle on a box's face is never culled.
        let exit = (fx.min(fy).min(fz) * EXIT_WIDENING).min(Vec4::splat(tmax));
        (enter, enter.cmple(exit).bitmask())
    }
}

impl Bvh4 {
    /// The tree over `tris` (hits name them through [`Bvh4::order`]); at most
    /// [`MAX_TRIANGLES`] triangles, and `params.max_prims_per_leaf` is clamped to 4.
    pub fn build(tris: &[Triangle], params: BvhBuildParams) -> Bvh4 {
        assert!(
            tris.len() <= MAX_TRIANGLES,
            "a 4-wide tree holds at most {MAX_TRIANGLES} triangles, got {}",
            tris.len()
        );
        let params = BvhBuildParams {
            max_prims_per_leaf: params.max_prims_per_leaf.clamp(1, MAX_LEAF),
            ..params
        };
        let mut tree = Bvh4::empty(tris.len());
        if tris.is_empty() {
            return tree;
        }
        let bvh2 = build_bvh2_from_tris(tris, params, &mut Duration::default());
        let mut depth = 0;
        tree.root = tree.collapse(&bvh2, tris, 0, 1, &mut depth);
        tree.stack_len = 3 * depth + 1;
        tree
    }

    /// A tree over `count` triangles with nothing in it yet.
    fn empty(count: usize) -> Bvh4 {
        Bvh4 {
            nodes: Vec::new(),
            root: EMPTY,
            blocks: Vec::new(),
            order: Vec::new(),
            count,
            stack_len: 1,
        }
    }

    /// The 4-wide subtree of `bvh2`'s node `id` (built over `tris`), at `level` (the root is
    /// at 1); `depth` keeps the deepest level with an inner node.
    fn collapse(
        &mut self,
        bvh2: &Bvh2,
        tris: &[Triangle],
        id: usize,
        level: usize,
        depth: &mut usize,
    ) -> ChildRef {
        let node = &bvh2.nodes[id];
        if node.prim_count > 0 {
            let run = node.first_index as usize..(node.first_index + node.prim_count) as usize;
            return self.leaf_run(tris, &bvh2.primitive_indices[run], level, depth);
        }
        // Open the inner child of largest area until four children are in hand: what the
        // binary tree's SAH put close together stays together.
        let mut children = vec![node.first_index as usize, node.first_index as usize + 1];
        while children.len() < 4 {
            let widest = children
                .iter()
                .enumerate()
                .filter(|&(_, &c)| bvh2.nodes[c].prim_count == 0)
                .max_by(|a, b| {
                    let area = |c: usize| bvh2.nodes[c].aabb.half_area();
                    area(*a.1).total_cmp(&area(*b.1))
                })
                .map(|(k, _)| k);
            let Some(k) = widest else { break };
            let opened = children.remove(k);
            let first = bvh2.nodes[opened].first_index as usize;
            children.insert(k, first + 1);
            children.insert(k, first);
        }
        *depth = (*depth).max(level);
        let index = self.nodes.len();
        self.nodes.push(Node4::empty());
        for (lane, &c) in children.iter().enumerate() {
            let child = self.collapse(bvh2, tris, c, level + 1, depth);
            let aabb = bvh2.nodes[c].aabb;
            self.nodes[index].set(lane, &aabb, child);
        }
        index as ChildRef
    }

    /// The triangles `run` (input indices) as one leaf, or under inner nodes where they are
    /// more than a leaf holds.
    fn leaf_run(
        &mut self,
        tris: &[Triangle],
        run: &[u32],
        level: usize,
        depth: &mut usize,
    ) -> ChildRef {
        if run.len() <= MAX_LEAF as usize {
            let block = self.blocks.len() as u32;
            let rt: Vec<RtTriangle> = run
                .iter()
                .map(|&i| RtTriangle::from(&tris[i as usize]))
                .collect();
            self.blocks.push(Tri4::new(&rt));
            for k in 0..4 {
                self.order.push(run[if k < run.len() { k } else { 0 }]);
            }
            return LEAF | block;
        }
        *depth = (*depth).max(level);
        let index = self.nodes.len();
        self.nodes.push(Node4::empty());
        for (lane, part) in run.chunks(run.len().div_ceil(4)).enumerate() {
            let aabb = part
                .iter()
                .fold(Aabb::empty(), |b, &i| b.union(&tris[i as usize].aabb()));
            let child = self.leaf_run(tris, part, level + 1, depth);
            self.nodes[index].set(lane, &aabb, child);
        }
        index as ChildRef
    }

    /// Input triangles.
    pub fn triangle_count(&self) -> usize {
        self.count
    }

    /// Per slot: a hit on slot `i` is input triangle `order()[i]`.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The triangle in slot `i`.
    pub fn triangle(&self, i: usize) -> RtTriangle {
        self.blocks[i / 4].triangle(i % 4)
    }

    /// The slot of the nearest triangle along `ray` with its `t` in `[tmin, tmax)`, and `t`.
    pub fn closest(&self, ray: &Ray) -> Option<(u32, f32)> {
        if self.root == EMPTY {
            return None;
        }
        let mut fixed = [(0u32, 0f32); FIXED_STACK];
        let mut grown;
        let stack: &mut [(ChildRef, f32)] = if self.stack_len <= fixed.len() {
            &mut fixed
        } else {
            grown = vec![(0u32, 0f32); self.stack_len];
            &mut grown
        };
        let boxes = RayBoxes::new(ray);
        let ray_tris = RayTris::new(ray);
        let mut best: Option<u32> = None;
        let mut tmax = ray.tmax;
        stack[0] = (self.root, ray.tmin);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (child, enter) = stack[top];
            if enter >= tmax {
                continue;
            }
            if child & LEAF != 0 {
                let block = child & !LEAF;
                if let Some((lane, t)) = self.blocks[block as usize].closest(&ray_tris, tmax) {
                    tmax = t;
                    best = Some(4 * block + lane as u32);
                }
                continue;
            }
            let node = &self.nodes[child as usize];
            let (enter, mut mask) = boxes.test(node, tmax);
            // The children met, farthest first on the stack so the nearest is taken next.
            let enter = enter.to_array();
            let base = top;
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let entry = (node.child[lane], enter[lane]);
                let mut k = top;
                while k > base && stack[k - 1].1 < entry.1 {
                    stack[k] = stack[k - 1];
                    k -= 1;
                }
                stack[k] = entry;
                top += 1;
            }
        }
        best.map(|i| (i, tmax))
    }

    /// Whether any triangle lies along `ray` with its `t` in `[tmin, tmax)`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.root == EMPTY {
            return false;
        }
        let mut fixed = [0u32; FIXED_STACK];
        let mut grown;
        let stack: &mut [ChildRef] = if self.stack_len <= fixed.len() {
            &mut fixed
        } else {
            grown = vec![0u32; self.stack_len];
            &mut grown
        };
        let boxes = RayBoxes::new(ray);
        let ray_tris = RayTris::new(ray);
        stack[0] = self.root;
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let child = stack[top];
            if child & LEAF != 0 {
                if self.blocks[(child & !LEAF) as usize].any(&ray_tris, ray.tmax) {
                    return true;
                }
                continue;
            }
            let node = &self.nodes[child as usize];
            let (_, mut mask) = boxes.test(node, ray.tmax);
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                stack[top] = node.child[lane];
                top += 1;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3A;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    use super::*;

    fn triangle(rng: &mut StdRng, centre: Vec3A, size: f32) -> Triangle {
        let mut corner = || {
            centre
                + Vec3A::new(
                    rng.random_range(-size..size),
                    rng.random_range(-size..size),
                    rng.random_range(-size..size),
                )
        };
        Triangle {
            v0: corner(),
            v1: corner(),
            v2: corner(),
        }
    }

    /// Checks every query against a test of every triangle: the same triangle test, so the
    /// nearest `t` is the same number.
    fn agrees_with_brute_force(tris: &[Triangle], rays: usize, seed: u64, min_hits: usize) {
        let tree = Bvh4::build(tris, BvhBuildParams::medium_build());
        tree_agrees_with_brute_force(&tree, tris, rays, seed, min_hits);
    }

    fn tree_agrees_with_brute_force(
        tree: &Bvh4,
        tris: &[Triangle],
        rays: usize,
        seed: u64,
        min_hits: usize,
    ) {
        assert_eq!(tree.triangle_count(), tris.len());
        let mut order = tree.order().to_vec();
        order.sort_unstable();
        order.dedup();
        assert!(order.iter().copied().eq(0..tris.len() as u32));
        let rt: Vec<RtTriangle> = tris.iter().map(RtTriangle::from).collect();
        let mut rng = StdRng::seed_from_u64(seed);
        let mut hits = 0;
        for _ in 0..rays {
            let o = Vec3A::new(
                rng.random_range(-60.0..60.0),
                rng.random_range(-60.0..60.0),
                rng.random_range(-60.0..60.0),
            );
            // Some directions along an axis or a plane, where boxes are flat in t.
            let mut d = Vec3A::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            match rng.random_range(0..6) {
                0 => d.x = 0.0,
                1 => d = Vec3A::new(0.0, 0.0, d.z.signum()),
                _ => {}
            }
            let d = d.normalize_or_zero();
            if d == Vec3A::ZERO {
                continue;
            }
            let tmin = if rng.random_bool(0.2) {
                rng.random_range(0.0..30.0)
            } else {
                0.0
            };
            let tmax = if rng.random_bool(0.3) {
                rng.random_range(tmin..120.0)
            } else {
                f32::INFINITY
            };
            let ray = Ray::new(o, d, tmin, tmax);
            let brute = rt
                .iter()
                .map(|t| t.intersect(&ray))
                .fold(f32::INFINITY, f32::min);
            let brute = (brute < tmax).then_some(brute);
            let found = tree.closest(&ray);
            assert_eq!(found.map(|(_, t)| t), brute, "ray {ray:?}");
            if let Some((i, t)) = found {
                hits += 1;
                let input = tree.order()[i as usize] as usize;
                assert_eq!(rt[input].intersect(&ray), t, "the hit names its triangle");
            }
            assert_eq!(tree.occluded(&ray), brute.is_some(), "ray {ray:?}");
        }
        assert!(hits >= min_hits, "{hits} hits of {rays} rays");
    }

    #[test]
    fn queries_find_what_testing_every_triangle_finds() {
        let mut rng = StdRng::seed_from_u64(3);
        // Clusters of small triangles (objects) and a few large ones (walls).
        let mut tris = Vec::new();
        for _ in 0..40 {
            let c = Vec3A::new(
                rng.random_range(-40.0..40.0),
                rng.random_range(-40.0..40.0),
                rng.random_range(-40.0..40.0),
            );
            for _ in 0..60 {
                tris.push(triangle(&mut rng, c, 4.0));
            }
        }
        for _ in 0..8 {
            tris.push(triangle(&mut rng, Vec3A::ZERO, 80.0));
        }
        agrees_with_brute_force(&tris, 20_000, 5, 4_000);
    }

    #[test]
    fn a_run_of_coincident_triangles_splits_into_leaves() {
        let mut rng = StdRng::seed_from_u64(4);
        let one = triangle(&mut rng, Vec3A::ZERO, 30.0);
        let mut tris = vec![one; 100];
        tris.extend((0..50).map(|_| triangle(&mut rng, Vec3A::splat(10.0), 20.0)));
        agrees_with_brute_force(&tris, 5_000, 6, 200);
    }

    #[test]
    fn a_run_longer_than_a_leaf_goes_under_inner_nodes() {
        // The builder keeps its leaves within the bound; a run handed over whole is split.
        let mut rng = StdRng::seed_from_u64(7);
        let tris: Vec<Triangle> = (0..300)
            .map(|_| triangle(&mut rng, Vec3A::ZERO, 25.0))
            .collect();
        let mut tree = Bvh4::empty(tris.len());
        let mut depth = 0;
        let run: Vec<u32> = (0..tris.len() as u32).collect();
        tree.root = tree.leaf_run(&tris, &run, 1, &mut depth);
        tree.stack_len = 3 * depth + 1;
        assert!(depth >= 3 && tree.nodes.len() > 20, "depth {depth}");
        tree_agrees_with_brute_force(&tree, &tris, 5_000, 8, 400);
    }

    #[test]
    fn an_empty_tree_meets_nothing() {
        let tree = Bvh4::build(&[], BvhBuildParams::medium_build());
        let ray = Ray::new_inf(Vec3A::ZERO, Vec3A::X);
        assert_eq!(tree.closest(&ray), None);
        assert!(!tree.occluded(&ray));
    }
}
