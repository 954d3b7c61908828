//! The glTF 2.0 metallic-roughness surface (the specification's appendix B): a Lambert
//! diffuse lobe and a GGX specular lobe with height-correlated Smith masking and Schlick's
//! Fresnel, `F0 = mix(0.04, base_colour, metallic)` (0.04 generalised to `0.08 * specular`,
//! Blender's and Mitsuba's specular level, and the grazing reflectance faded out below 2 %
//! as [`MetallicRoughness::f90`] says), the diffuse weighted by `1 - F` and
//! coloured `base_colour * (1 - metallic)`. Colours are linear RGB. As in the specification,
//! `1 - F` is taken at each half vector rather than from what the specular lobe reflects for
//! the view, so the model conserves energy up to about 40 degrees from the normal and gains
//! some at grazing views (14 % at 74 degrees for a white dielectric of roughness 0.3).
//!
//! Sampling picks the specular lobe with a probability that follows the lobes' expected
//! weights at `wo` (Schlick's reflectance there against the diffuse colour it leaves), draws
//! the GGX normals visible from `wo` for it and a cosine-weighted direction for the diffuse
//! lobe, and reports the mixture's density, so that the estimate is unbiased wherever the
//! value is non-zero and MIS weights can use [`MetallicRoughness::pdf`].

use std::f32::consts::PI;

use glam::Vec3;

use super::microfacet::{Ggx, fresnel_schlick, reflect};

/// Reflectance at normal incidence of glTF's dielectrics (index of refraction 1.5).
pub const DIELECTRIC_F0: f32 = 0.04;

/// One sampled direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BsdfSample {
    pub wi: Vec3,
    /// The value at `(wo, wi)`, per steradian.
    pub f: Vec3,
    /// The mixture's density of `wi`, per steradian.
    pub pdf: f32,
    /// `f * wi.z / pdf`: what the path's throughput is multiplied by.
    pub weight: Vec3,
}

/// A glTF metallic-roughness material at one surface point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetallicRoughness {
    /// Linear RGB, each in `[0, 1]`.
    pub base_colour: Vec3,
    /// 0 = dielectric, 1 = metal.
    pub metallic: f32,
    /// Perceptual roughness; the GGX width is its square.
    pub roughness: f32,
    /// Dielectric specular level in `[0, 1]`, as Blender's and Mitsuba 3's principled BSDFs
    /// define it: `F0 = 0.08 * specular`, so 0.5 is glTF's fixed [`DIELECTRIC_F0`].
    pub specular: f32,
}

/// Rec. 709 luminance of a linear colour.
pub fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// A cosine-weighted direction in the upper hemisphere (density `wi.z / π`).
pub fn cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let r = u[0].sqrt();
    let phi = 2.0 * PI * u[1];
    Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u[0]).max(0.0).sqrt())
}

impl MetallicRoughness {
    /// The surface a scene material gives a point of base colour `base_colour`: each
    /// parameter clamped to `[0, 1]`, a non-finite one replaced by its default (metallic 0,
    /// roughness 0.5, specular 0.5).
    pub fn from_scene(base_colour: Vec3, material: &crate::scene::Material) -> MetallicRoughness {
        let unit = |x: f32, default: f32| {
            if x.is_finite() {
                x.clamp(0.0, 1.0)
            } else {
                default
            }
        };
        MetallicRoughness {
            base_colour: base_colour.clamp(Vec3::ZERO, Vec3::ONE),
            metallic: unit(material.metallic, 0.0),
            roughness: unit(material.roughness, 0.5),
            specular: unit(material.specular, 0.5),
        }
    }

    /// No specular layer and no metal: Fresnel is 0 at every angle and the surface is exactly
    /// Lambertian (see [`MetallicRoughness::f90`]).
    pub fn is_lambertian(&self) -> bool {
        self.specular == 0.0 && self.metallic == 0.0
    }

    pub fn f0(&self) -> Vec3 {
        let dielectric = 2.0 * DIELECTRIC_F0 * self.specular.clamp(0.0, 1.0);
        Vec3::splat(dielectric).lerp(self.base_colour, self.metallic.clamp(0.0, 1.0))
    }

    /// Reflectance at grazing incidence: 1, except that reflectance at normal incidence below
    /// 2 % fades it to 0 (Filament's and Unreal's rule, `clamp(50 * mean(F0), 0, 1)`: no real
    /// dielectric is that dark, so it stands for a surface with no specular layer, and
    /// `specular = 0` is then exactly Lambertian).
    pub fn f90(&self) -> Vec3 {
        let f0 = self.f0();
        Vec3::splat((50.0 * (f0.x + f0.y + f0.z) / 3.0).clamp(0.0, 1.0))
    }

    /// Schlick's Fresnel reflectance at `cos_theta` between the view and the micronormal.
    pub fn fresnel(&self, cos_theta: f32) -> Vec3 {
        fresnel_schlick(self.f0(), self.f90(), cos_theta)
    }

    fn diffuse_colour(&self) -> Vec3 {
        self.base_colour * (1.0 - self.metallic.clamp(0.0, 1.0))
    }

    pub fn ggx(&self) -> Ggx {
        Ggx::from_roughness(self.roughness)
    }

    /// The value for light from `wi` seen from `wo`, per steradian (no cosine).
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        self.at(wo).map_or(Vec3::ZERO, |b| b.eval_pdf(wi).0)
    }

    /// The probability of sampling the specular lobe from `wo`.
    pub fn specular_probability(&self, wo: Vec3) -> f32 {
        specular_probability(self.fresnel(wo.z), self.diffuse_colour())
    }

    /// The density [`MetallicRoughness::sample`] draws `wi` with, per steradian.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.at(wo).map_or(0.0, |b| b.eval_pdf(wi).1)
    }

    /// Draws `wi` for `wo` with the uniform numbers `u_lobe` (which lobe) and `u`; `None`
    /// where the drawn direction leaves the upper hemisphere (the sample carries no light).
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: [f32; 2]) -> Option<BsdfSample> {
        self.at(wo)?.sample(u_lobe, u)
    }

    /// The surface seen from `wo`, with what every query from there shares computed once;
    /// `None` from below the surface, where it reflects nothing.
    pub fn at(&self, wo: Vec3) -> Option<BsdfAt> {
        if wo.z <= 0.0 {
            return None;
        }
        let ggx = self.ggx();
        let (f0, f90) = (self.f0(), self.f90());
        let diffuse = self.diffuse_colour();
        Some(BsdfAt {
            wo,
            f0,
            f90,
            diffuse_over_pi: diffuse / PI,
            alpha2: ggx.alpha() * ggx.alpha(),
            lambda_wo: ggx.lambda(wo),
            specular_probability: specular_probability(fresnel_schlick(f0, f90, wo.z), diffuse),
            ggx,
        })
    }
}

/// The specular lobe's share of the samples: Schlick's reflectance `f` against the diffuse
/// colour the rest leaves, by luminance.
fn specular_probability(f: Vec3, diffuse: Vec3) -> f32 {
    let s = luminance(f);
    let d = luminance(diffuse) * (1.0 - s);
    if s + d > 0.0 { s / (s + d) } else { 1.0 }
}

/// A [`MetallicRoughness`] seen from one direction `wo` (upper hemisphere): the value and the
/// density of a direction `wi` share the half vector, the distribution and the masking.
#[derive(Debug, Clone, Copy)]
pub struct BsdfAt {
    wo: Vec3,
    f0: Vec3,
    f90: Vec3,
    diffuse_over_pi: Vec3,
    alpha2: f32,
    lambda_wo: f32,
    specular_probability: f32,
    ggx: Ggx,
}

impl BsdfAt {
    /// The value for light from `wi` (per steradian, no cosine) and the density
    /// [`BsdfAt::sample`] draws `wi` with (per steradian).
    pub fn eval_pdf(&self, wi: Vec3) -> (Vec3, f32) {
        let wo = self.wo;
        if wi.z <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let h = (wo + wi).normalize();
        // D(h) for GGX; h.z > 0 as both directions are above the surface.
        let c2 = h.z * h.z;
        let t = c2 * (self.alpha2 - 1.0) + 1.0;
        let d = self.alpha2 / (PI * t * t);
        let g2 = 1.0 / (1.0 + self.lambda_wo + self.ggx.lambda(wi));
        let f = fresnel_schlick(self.f0, self.f90, wo.dot(h));
        let value = f * (d * g2 / (4.0 * wo.z * wi.z)) + (Vec3::ONE - f) * self.diffuse_over_pi;
        // The visible-normal density D_wo(h) / (4 wo.h) with D_wo(h) = G1(wo) wo.h D(h) / wo.z;
        // wo.h > 0 for a reflection.
        let g1 = 1.0 / (1.0 + self.lambda_wo);
        let p = self.specular_probability;
        let pdf = p * (g1 * d / (4.0 * wo.z)) + (1.0 - p) * wi.z / PI;
        (value, pdf)
    }

    /// Draws `wi` with the uniform numbers `u_lobe` (which lobe) and `u`; `None` where the
    /// drawn direction leaves the upper hemisphere (the sample carries no light).
    pub fn sample(&self, u_lobe: f32, u: [f32; 2]) -> Option<BsdfSample> {
        let wi = if u_lobe < self.specular_probability {
            reflect(self.wo, self.ggx.sample_visible(self.wo, u))
        } else {
            cosine_hemisphere(u)
        };
        if wi.z <= 0.0 {
            return None;
        }
        let (f, pdf) = self.eval_pdf(wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(BsdfSample {
            wi,
            f,
            pdf,
            weight: f * (wi.z / pdf),
        })
    }
}

/// A Lambertian surface of albedo `albedo`: what the furnace tests light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambert {
    pub albedo: Vec3,
}

impl Lambert {
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            Vec3::ZERO
        } else {
            self.albedo / PI
        }
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            0.0
        } else {
            wi.z / PI
        }
    }

    pub fn sample(&self, wo: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
        let wi = cosine_hemisphere(u);
        let pdf = self.pdf(wo, wi);
        (pdf > 0.0).then(|| BsdfSample {
            wi,
            f: self.eval(wo, wi),
            pdf,
            weight: self.albedo,
        })
    }
}
