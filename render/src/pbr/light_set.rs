//! The lights of one view as the path tracer sees them: the scene's point and square area
//! lights as [`Emitter`]s, plus an environment, with one light drawn per shading point for
//! next-event estimation and the densities that multiple importance sampling needs when a
//! continuation ray finds a light instead.
//!
//! Brightness follows [`crate::scene::Light::intensity`] and the direct shader's exposure: a
//! point light of intensity 1 at 1 m gives a white Lambertian surface facing it radiance one.
//! The direct shader's diffuse term carries no `1/π` and a physically based one does, so
//! every emitter here is `π` times the direct shader's light: a point light's intensity is
//! `π 10^6 intensity colour` (mm²), and an area light of side `s` sends the same intensity
//! along its normal from a Lambertian square, radiance `π 10^6 intensity colour / s²`. The
//! direct shader's ambient term becomes a constant environment of that radiance, which gives
//! an unoccluded white Lambertian surface the same radiance as the ambient term does.

use std::f32::consts::PI;

use glam::{Vec3, Vec3A};
use obvhs::ray::Ray;

use super::emitters::{AreaShape, Emitter};
use super::environment::EnvironmentMap;
use crate::accel::WorldBvh;
use crate::scene::{Light, LightShape};
use crate::shade::lights::orthonormal_basis;

/// One light sample for a shaded point.
#[derive(Debug, Clone, Copy)]
pub struct LightSample {
    /// Unit direction towards the light.
    pub direction: Vec3,
    /// Distance to the sampled point; infinite for the environment.
    pub distance: f32,
    /// Radiance arriving along `direction` (for a point light: intensity / distance²).
    pub radiance: Vec3,
    /// Density per steradian, including the probability of choosing this light.
    pub pdf: f32,
    /// No ray can hit the light (a point light): no MIS weight.
    pub is_delta: bool,
    /// Which emitter, or `None` for the environment.
    pub emitter: Option<usize>,
}

/// A light a ray found before any surface.
#[derive(Debug, Clone, Copy)]
pub struct EmitterHit {
    pub emitter: usize,
    pub t: f32,
    /// Radiance towards the ray origin (zero from the back of the emitter).
    pub radiance: Vec3,
}

/// The lights of one view.
#[derive(Debug, Clone)]
pub struct LightSet {
    emitters: Vec<Emitter>,
    /// `emitters[k]`'s surface (`None` for a point light), prepared once.
    shapes: Vec<Option<AreaShape>>,
    environment: Option<EnvironmentMap>,
}

/// The emitter that renders `light` at the direct shader's brightness (see the module docs);
/// `None` for lights that send nothing.
pub fn emitter_of(light: &Light) -> Option<Emitter> {
    let power = light.colour * light.intensity.max(0.0) * (PI * 1.0e6);
    if !power.is_finite() || power.max_element() <= 0.0 {
        return None;
    }
    match light.shape {
        LightShape::Point => Some(Emitter::Point {
            position: light.position_mm,
            intensity: power,
        }),
        LightShape::Area { size_mm, normal } => {
            let n = normal.normalize_or_zero();
            if !(size_mm.is_finite() && size_mm > 0.0) || n == Vec3::ZERO {
                // The direct shader draws a degenerate square as a point.
                return Some(Emitter::Point {
                    position: light.position_mm,
                    intensity: power,
                });
            }
            let (t, b) = orthonormal_basis(n);
            let (edge_u, edge_v) = if t.cross(b).dot(n) > 0.0 {
                (t * size_mm, b * size_mm)
            } else {
                (b * size_mm, t * size_mm)
            };
            Some(Emitter::Quad {
                corner: light.position_mm - 0.5 * (edge_u + edge_v),
                edge_u,
                edge_v,
                radiance: power / (size_mm * size_mm),
            })
        }
    }
}

impl LightSet {
    /// The view's lights and, where `ambient` is not black, a constant environment of it.
    pub fn from_view(lights: &[Light], ambient: Vec3) -> LightSet {
        LightSet::new(
            lights.iter().filter_map(emitter_of).collect(),
            (ambient.max_element() > 0.0).then(|| EnvironmentMap::constant(ambient)),
        )
    }

    /// These emitters and that environment.
    pub fn new(emitters: Vec<Emitter>, environment: Option<EnvironmentMap>) -> LightSet {
        LightSet {
            shapes: emitters.iter().map(Emitter::shape).collect(),
            emitters,
            environment,
        }
    }

    pub fn emitters(&self) -> &[Emitter] {
        &self.emitters
    }

    pub fn environment(&self) -> Option<&EnvironmentMap> {
        self.environment.as_ref()
    }

    /// Lights to choose from: the emitters and the environment.
    pub fn count(&self) -> usize {
        self.emitters.len() + usize::from(self.environment.is_some())
    }

    fn choice_probability(&self) -> f32 {
        1.0 / self.count().max(1) as f32
    }

    /// One light chosen uniformly by `u_choice` and a point on it drawn with `u`.
    pub fn sample(&self, at: Vec3, u_choice: f32, u: [f32; 2]) -> Option<LightSample> {
        let n = self.count();
        if n == 0 {
            return None;
        }
        let k = ((u_choice * n as f32) as usize).min(n - 1);
        let choice = self.choice_probability();
        if k == self.emitters.len() {
            let s = self.environment.as_ref()?.sample(u)?;
            return Some(LightSample {
                direction: s.direction,
                distance: f32::INFINITY,
                radiance: s.radiance,
                pdf: s.pdf * choice,
                is_delta: false,
                emitter: None,
            });
        }
        let s = match &self.shapes[k] {
            Some(shape) => shape.sample(at, u)?,
            None => self.emitters[k].sample(at, u)?,
        };
        Some(LightSample {
            direction: s.direction,
            distance: s.distance,
            radiance: s.radiance,
            pdf: s.pdf * choice,
            is_delta: s.is_delta,
            emitter: Some(k),
        })
    }

    /// The density [`LightSet::sample`] gives to the point `on` of emitter `k` seen from `at`.
    pub fn emitter_pdf(&self, k: usize, at: Vec3, on: Vec3) -> f32 {
        self.shapes[k].map_or(0.0, |s| s.pdf(at, on)) * self.choice_probability()
    }

    /// The density [`LightSet::sample`] gives to the environment along unit `dir`.
    pub fn environment_pdf(&self, dir: Vec3) -> f32 {
        self.environment
            .as_ref()
            .map_or(0.0, |e| e.pdf(dir) * self.choice_probability())
    }

    /// The environment's radiance along unit `dir` (black without one).
    pub fn environment_radiance(&self, dir: Vec3) -> Vec3 {
        self.environment
            .as_ref()
            .map_or(Vec3::ZERO, |e| e.radiance(dir))
    }

    /// The nearest emitter along the unit-direction ray `origin + t dir` before `t_max`.
    pub fn hit(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<EmitterHit> {
        let mut best: Option<EmitterHit> = None;
        for (k, shape) in self.shapes.iter().enumerate() {
            if let Some(e) = shape
                && let Some(t) = e.intersect(origin, dir)
                && t < best.map_or(t_max, |b| b.t)
            {
                best = Some(EmitterHit {
                    emitter: k,
                    t,
                    radiance: e.radiance_along(-dir),
                });
            }
        }
        best
    }

    /// Whether the segment from `origin` to `sample`'s light is blocked by the scene or by
    /// another emitter (emitters are opaque surfaces, as in Mitsuba).
    pub fn occluded(&self, world: &WorldBvh, origin: Vec3, sample: &LightSample) -> bool {
        // Stop short of the sampled point so that the light's own surface never blocks it.
        let t_max = if sample.distance.is_finite() {
            sample.distance * (1.0 - 1.0e-4)
        } else {
            f32::INFINITY
        };
        let blocked_by_emitter = self.shapes.iter().enumerate().any(|(k, e)| {
            Some(k) != sample.emitter
                && e.and_then(|e| e.intersect(origin, sample.direction))
                    .is_some_and(|t| t < t_max)
        });
        blocked_by_emitter
            || world.occluded(&Ray::new(
                Vec3A::from(origin),
                Vec3A::from(sample.direction),
                0.0,
                t_max,
            ))
    }
}
