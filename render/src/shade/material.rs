//! Surface response: albedo lookup, Lambertian diffuse and a normalised Blinn-Phong lobe.
//!
//! Radiance is scaled so that a white Lambertian surface lit head-on by irradiance 1 renders
//! at 1 (full scale), the convention of [`crate::scene::Light::intensity`]; the diffuse term
//! therefore carries no 1/pi, and the specular lobe is normalised the same way (its integral
//! against the cosine stays near the specular weight for every roughness).

use glam::Vec3;
use scenes::Mesh;

use super::tonemap::srgb8_to_linear3;
use crate::scene::Material;

/// The linear albedo at barycentrics `(u, v)` of triangle `tri`: texture, else vertex colour,
/// else `flat` (sRGB bytes), times the material's tint.
#[inline]
pub fn albedo(mesh: &Mesh, tri: usize, u: f32, v: f32, flat: [u8; 3], material: &Material) -> Vec3 {
    srgb8_to_linear3(mesh.color_at(tri, u, v, flat)) * material.tint
}

/// Blinn-Phong exponent for a roughness in `[0, 1]`: the usual `2 / alpha^2 - 2` with
/// `alpha = roughness^2`, so roughness 0.5 gives about 30 and 1 a broad lobe. Alpha is kept
/// above 0.03 so that a mirror-like material still has a highlight larger than a pixel.
#[inline]
pub fn shininess(roughness: f32) -> f32 {
    let r = if roughness.is_finite() {
        roughness.clamp(0.0, 1.0)
    } else {
        0.5
    };
    let alpha = (r * r).max(0.03);
    2.0 / (alpha * alpha) - 2.0
}

/// A material prepared for shading one hit (the exponent computed once per hit).
#[derive(Debug, Clone, Copy)]
pub struct Brdf {
    pub albedo: Vec3,
    specular: f32,
    shininess: f32,
    /// `(s + 8) / 8`: the Blinn-Phong energy normalisation without the 1/pi (see the top).
    norm: f32,
}

impl Brdf {
    pub fn new(albedo: Vec3, material: &Material) -> Brdf {
        let s = shininess(material.roughness);
        let specular = if material.specular.is_finite() {
            material.specular.clamp(0.0, 1.0)
        } else {
            0.0
        };
        Brdf {
            albedo,
            specular,
            shininess: s,
            norm: (s + 8.0) / 8.0,
        }
    }

    /// Reflected radiance per unit irradiance (normal incidence) from unit direction `l`
    /// towards unit direction `view`, about shading normal `n`, cosine included. The highlight
    /// is white, as on dielectrics, and adds to the diffuse term.
    #[inline]
    pub fn eval(&self, n: Vec3, l: Vec3, view: Vec3) -> Vec3 {
        let cos = n.dot(l);
        if cos <= 0.0 {
            return Vec3::ZERO;
        }
        let mut f = self.albedo;
        if self.specular > 0.0 {
            let h = (l + view).normalize_or_zero();
            let nh = n.dot(h).max(0.0);
            f += Vec3::splat(self.specular * self.norm * nh.powf(self.shininess));
        }
        f * cos
    }
}
