//! The GGX (Trowbridge-Reitz) microfacet distribution with the height-correlated Smith
//! masking-shadowing term, and sampling of the normals visible from a direction (Heitz 2018,
//! "Sampling the GGX Distribution of Visible Normals"), isotropic.
//!
//! `alpha` is the distribution's width (glTF: `roughness^2`). It is clamped to
//! [`MIN_ALPHA`], below which the lobe is narrower than f32 directions resolve.

use std::f32::consts::PI;

use glam::Vec3;

/// The narrowest lobe: a near-mirror, still a finite density.
pub const MIN_ALPHA: f32 = 1e-3;

/// An isotropic GGX distribution of microfacet normals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ggx {
    alpha: f32,
}

impl Ggx {
    /// The distribution of width `alpha`, clamped to `[MIN_ALPHA, 1]`.
    pub fn new(alpha: f32) -> Ggx {
        Ggx {
            alpha: if alpha.is_finite() {
                alpha.clamp(MIN_ALPHA, 1.0)
            } else {
                1.0
            },
        }
    }

    /// glTF's parameterisation: `alpha = roughness^2`.
    pub fn from_roughness(roughness: f32) -> Ggx {
        Ggx::new(roughness * roughness)
    }

    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// The density of microfacet normals `h` per steradian of normal, projected:
    /// `∫ D(h) h.z dω_h = 1` over the upper hemisphere.
    pub fn d(&self, h: Vec3) -> f32 {
        if h.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let c2 = h.z * h.z;
        let t = c2 * (a2 - 1.0) + 1.0;
        a2 / (PI * t * t)
    }

    /// Smith's `Λ(w)` for GGX: `(sqrt(1 + alpha^2 tan^2 θ) - 1) / 2`.
    pub fn lambda(&self, w: Vec3) -> f32 {
        let c2 = w.z * w.z;
        if c2 <= 0.0 {
            return f32::INFINITY;
        }
        let tan2 = ((1.0 - c2) / c2).max(0.0);
        0.5 * ((1.0 + self.alpha * self.alpha * tan2).sqrt() - 1.0)
    }

    /// The masking of direction `w`: `1 / (1 + Λ(w))`.
    pub fn g1(&self, w: Vec3) -> f32 {
        if w.z <= 0.0 {
            return 0.0;
        }
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing of the pair: `1 / (1 + Λ(wo) + Λ(wi))`.
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// The density of normals visible from `wo`: `G1(wo) max(0, wo.h) D(h) / wo.z`, which
    /// integrates to 1 over the normals.
    pub fn visible_d(&self, wo: Vec3, h: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo) * wo.dot(h).max(0.0) * self.d(h) / wo.z
    }

    /// A normal drawn from [`Ggx::visible_d`] for `wo` (upper hemisphere) with the uniform
    /// numbers `u` in `[0, 1)^2`.
    pub fn sample_visible(&self, wo: Vec3, u: [f32; 2]) -> Vec3 {
        let a = self.alpha;
        // The view direction in the stretched space where the distribution is a hemisphere.
        let v = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let len2 = v.x * v.x + v.y * v.y;
        let t1 = if len2 > 0.0 {
            Vec3::new(-v.y, v.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = v.cross(t1);
        // A point on the disc of the hemisphere's projection, warped to its visible half.
        let r = u[0].sqrt();
        let phi = 2.0 * PI * u[1];
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + v.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let pz = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        let n = p1 * t1 + p2 * t2 + pz * v;
        Vec3::new(a * n.x, a * n.y, n.z.max(1e-7)).normalize()
    }
}

/// Schlick's approximation of Fresnel reflectance at `cos_theta` for normal-incidence
/// reflectance `f0` and grazing reflectance `f90` (per channel; 1 in Schlick's original).
pub fn fresnel_schlick(f0: Vec3, f90: Vec3, cos_theta: f32) -> Vec3 {
    let m = (1.0 - cos_theta.clamp(0.0, 1.0)).powi(5);
    f0 + (f90 - f0) * m
}

/// The mirror image of `w` about the normal `h`.
pub fn reflect(w: Vec3, h: Vec3) -> Vec3 {
    2.0 * w.dot(h) * h - w
}
