//! Direct lighting: points on the lights and shadow rays towards them.
//!
//! A point light casts hard shadows. An area light is a one-sided square Lambertian emitter;
//! each shadow ray goes to a stratified point on the square, so shadows get a penumbra. The
//! strata of one pixel are spread over its pixel samples and light samples together (and
//! rotated per pixel and light), so even one ray per pixel covers the square across
//! neighbouring pixels instead of repeating one point.
//!
//! Falloff (see [`crate::scene::Light::intensity`]): irradiance `intensity * colour *
//! (1000 mm / d)^2` times the cosines, so intensity 1 at 1 m lights a white surface facing
//! the light to full scale. An area light's intensity is its total, spread over the square.

use glam::{Vec2, Vec3, Vec3A};
use obvhs::ray::Ray;

use super::material::Brdf;
use super::sampler::{Sampler, mix64, stratified};
use crate::scene::{Light, LightShape};

/// A shaded point as the light loop needs it.
#[derive(Debug, Clone, Copy)]
pub struct SurfacePoint {
    /// Origin for secondary rays: the hit moved off the surface along `geometric`.
    pub origin: Vec3,
    /// Unit geometric normal facing the viewer.
    pub geometric: Vec3,
    /// Unit shading normal facing the viewer.
    pub shading: Vec3,
    /// Unit direction towards the viewer.
    pub view: Vec3,
}

/// Which stratum of a pixel's light samples a pixel sample uses.
#[derive(Debug, Clone, Copy)]
pub struct LightStrata {
    /// Index of this pixel sample and the pixel's sample count.
    pub sample: u32,
    pub samples: u32,
    /// Shadow rays per area light per pixel sample.
    pub per_sample: u32,
    /// Per-pixel rotation of the stratum index (from the pixel's hash).
    pub rotation: u64,
}

/// Two unit vectors spanning the plane perpendicular to unit `n` (Duff et al. 2017).
#[inline]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// A point on `light` for the unit-square sample `xi`, with the emitter's cosine factor
/// towards `towards` (1 for point lights, 0 behind an area light).
#[inline]
fn light_point(light: &Light, xi: Vec2, towards: Vec3) -> (Vec3, f32) {
    match light.shape {
        LightShape::Point => (light.position_mm, 1.0),
        LightShape::Area { size_mm, normal } => {
            let n = normal.normalize_or_zero();
            if n == Vec3::ZERO {
                return (light.position_mm, 1.0);
            }
            let (t, b) = orthonormal_basis(n);
            let size = if size_mm.is_finite() {
                size_mm.max(0.0)
            } else {
                0.0
            };
            let p = light.position_mm + (t * (xi.x - 0.5) + b * (xi.y - 0.5)) * size;
            let emit = n.dot((towards - p).normalize_or_zero()).max(0.0);
            (p, emit)
        }
    }
}

/// One light sample of a shaded point: what it adds unless `shadow` is blocked.
#[derive(Debug, Clone, Copy)]
pub struct LightSample {
    /// Reflected radiance from this sample, before the light's scale.
    pub value: Vec3,
    /// The segment to the light that must be clear (`None` when shadows are off).
    pub shadow: Option<Ray>,
}

/// The samples of one light, in the order [`gather`] pushed them.
#[derive(Debug, Clone, Copy)]
pub struct LightGroup {
    pub scale: Vec3,
    pub samples: u32,
}

/// The light samples of `point` (shadow rays left open), appended to `samples` with one
/// entry per light in `groups`. [`resolve`] adds them up once the shadow rays are answered;
/// splitting the two lets neighbouring pixels' shadow rays be traced together.
#[allow(clippy::too_many_arguments)]
pub fn gather(
    lights: &[Light],
    point: &SurfacePoint,
    brdf: &Brdf,
    shadows: bool,
    strata: &LightStrata,
    sampler: &mut Sampler,
    samples: &mut Vec<LightSample>,
    groups: &mut Vec<LightGroup>,
) {
    for (k, light) in lights.iter().enumerate() {
        let area = matches!(light.shape, LightShape::Area { .. });
        let n = if area { strata.per_sample.max(1) } else { 1 };
        let count = strata.samples.max(1) * n;
        let rotation = (mix64(strata.rotation.wrapping_add(k as u64)) % count as u64) as u32;
        let first = samples.len();
        for j in 0..n {
            let xi = if area {
                let stratum = (strata.sample * n + j + rotation) % count;
                stratified(stratum, count, sampler.next_2d())
            } else {
                Vec2::ZERO
            };
            let (lp, emit) = light_point(light, xi, point.origin);
            let to_light = lp - point.origin;
            let d2 = to_light.length_squared();
            if emit <= 0.0 || d2.is_nan() || d2 <= 0.0 {
                continue;
            }
            let l = to_light / d2.sqrt();
            // A light behind the true surface cannot reach it, whatever the shading normal
            // says (smooth normals would otherwise leak light across terminators).
            if point.geometric.dot(l) <= 0.0 {
                continue;
            }
            let f = brdf.eval(point.shading, l, point.view);
            if f == Vec3::ZERO {
                continue;
            }
            // Parameter 1 is the light itself; lights are not geometry, so the whole segment
            // must be clear.
            let shadow = shadows
                .then(|| Ray::new(Vec3A::from(point.origin), Vec3A::from(to_light), 0.0, 1.0));
            samples.push(LightSample {
                value: f * (emit * 1.0e6 / d2),
                shadow,
            });
        }
        groups.push(LightGroup {
            scale: light.colour * light.intensity.max(0.0) / n as f32,
            samples: (samples.len() - first) as u32,
        });
    }
}

/// The direct radiance of gathered samples; `blocked[i]` says whether sample `i`'s shadow
/// ray hit something.
pub fn resolve(samples: &[LightSample], groups: &[LightGroup], blocked: &[bool]) -> Vec3 {
    let mut total = Vec3::ZERO;
    let mut i = 0;
    for g in groups {
        let mut sum = Vec3::ZERO;
        for _ in 0..g.samples {
            if !blocked[i] {
                sum += samples[i].value;
            }
            i += 1;
        }
        total += sum * g.scale;
    }
    total
}
