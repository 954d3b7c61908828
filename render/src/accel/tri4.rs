//! Four triangles in structure-of-arrays order, met by one ray in one 4-lane test: `obvhs`'s
//! Möller-Trumbore ([`RtTriangle::intersect`]) lane by lane, with its operations in the same
//! order (glam's cross product and its `(x + y) + z` dot product), so every lane's `t` is the
//! number the scalar test gives for that triangle.

use glam::{Vec3A, Vec4};
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;

/// A 3-vector per lane.
#[derive(Clone, Copy)]
struct Vec3x4 {
    x: Vec4,
    y: Vec4,
    z: Vec4,
}

impl Vec3x4 {
    fn splat(v: Vec3A) -> Vec3x4 {
        Vec3x4 {
            x: Vec4::splat(v.x),
            y: Vec4::splat(v.y),
            z: Vec4::splat(v.z),
        }
    }

    fn lane(&self, k: usize) -> Vec3A {
        Vec3A::new(self.x[k], self.y[k], self.z[k])
    }

    fn gather(v: [Vec3A; 4]) -> Vec3x4 {
        Vec3x4 {
            x: Vec4::from_array(v.map(|p| p.x)),
            y: Vec4::from_array(v.map(|p| p.y)),
            z: Vec4::from_array(v.map(|p| p.z)),
        }
    }

    #[inline(always)]
    fn sub(self, o: Vec3x4) -> Vec3x4 {
        Vec3x4 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    #[inline(always)]
    fn cross(self, o: Vec3x4) -> Vec3x4 {
        Vec3x4 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }

    #[inline(always)]
    fn dot(self, o: Vec3x4) -> Vec4 {
        (self.x * o.x + self.y * o.y) + self.z * o.z
    }
}

/// Up to four triangles; a block of fewer repeats its first triangle in the spare lanes.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
pub struct Tri4 {
    v0: Vec3x4,
    e1: Vec3x4,
    e2: Vec3x4,
    ng: Vec3x4,
}

/// A ray's terms every block test shares.
pub struct RayTris {
    origin: Vec3x4,
    direction: Vec3x4,
    tmin: Vec4,
}

impl RayTris {
    pub fn new(ray: &Ray) -> RayTris {
        RayTris {
            origin: Vec3x4::splat(ray.origin),
            direction: Vec3x4::splat(ray.direction),
            tmin: Vec4::splat(ray.tmin),
        }
    }
}

impl Tri4 {
    /// The block of `tris` (one to four).
    pub fn new(tris: &[RtTriangle]) -> Tri4 {
        assert!(
            (1..=4).contains(&tris.len()),
            "a block holds 1 to 4 triangles"
        );
        let lane = |k: usize| &tris[if k < tris.len() { k } else { 0 }];
        let field =
            |f: fn(&RtTriangle) -> Vec3A| Vec3x4::gather(std::array::from_fn(|k| f(lane(k))));
        Tri4 {
            v0: field(|t| t.v0),
            e1: field(|t| t.e1),
            e2: field(|t| t.e2),
            ng: field(|t| t.ng),
        }
    }

    /// The triangle in lane `k`, as it was given.
    pub fn triangle(&self, k: usize) -> RtTriangle {
        RtTriangle {
            v0: self.v0.lane(k),
            e1: self.e1.lane(k),
            e2: self.e2.lane(k),
            ng: self.ng.lane(k),
        }
    }

    /// The nearest lane the ray meets with `t` in `[tmin, tmax)`, the first of equals.
    #[inline(always)]
    pub fn closest(&self, ray: &RayTris, tmax: f32) -> Option<(usize, f32)> {
        let (t, mut mask) = self.hits(ray, tmax);
        let t = t.to_array();
        let mut best: Option<(usize, f32)> = None;
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if best.is_none_or(|(_, b)| t[lane] < b) {
                best = Some((lane, t[lane]));
            }
        }
        best
    }

    /// Whether the ray meets any lane with `t` in `[tmin, tmax)`.
    #[inline(always)]
    pub fn any(&self, ray: &RayTris, tmax: f32) -> bool {
        self.hits(ray, tmax).1 != 0
    }

    /// Each lane's `t` and the mask of lanes met within `[tmin, tmax)`.
    #[inline(always)]
    fn hits(&self, ray: &RayTris, tmax: f32) -> (Vec4, u32) {
        let c = self.v0.sub(ray.origin);
        let r = ray.direction.cross(c);
        let inv_det = Vec4::ONE / self.ng.dot(ray.direction);
        let u = r.dot(self.e2) * inv_det;
        let v = r.dot(self.e1) * inv_det;
        let w = Vec4::ONE - u - v;
        // A negative zero is outside, as in the scalar test's sign-bit check.
        let inside = !(u.is_negative_bitmask() | v.is_negative_bitmask() | w.is_negative_bitmask());
        let t = self.ng.dot(c) * inv_det;
        let valid = inv_det.cmpne(Vec4::ZERO).bitmask()
            & t.cmpge(ray.tmin).bitmask()
            & t.cmplt(Vec4::splat(tmax)).bitmask();
        (t, inside & valid & 0xf)
    }
}
