//! Emitters that next-event estimation samples: points, and one-sided quads and discs of
//! constant radiance. A sample is a point on the light with the radiance it sends towards the
//! shaded point and the density per steradian seen from there, so that area lights combine
//! with BSDF sampling by multiple importance sampling.
//!
//! Units: positions in mm; a point light's intensity is radiance-equivalent power per
//! steradian (W/sr), so the irradiance it gives at distance `d` is `I cos θ / d²` with `d` in
//! the same length unit as the caller uses for areas. Area lights have radiance per unit of
//! their own area's length squared.

use std::f32::consts::PI;

use glam::Vec3;

use crate::shade::lights::orthonormal_basis;

/// One sampled point on an emitter as seen from a shaded point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmitterSample {
    /// The sampled point on the emitter.
    pub position: Vec3,
    /// Unit direction from the shaded point towards `position`.
    pub direction: Vec3,
    pub distance: f32,
    /// Radiance arriving along `direction` (for a point light: intensity / distance², and
    /// `pdf` is 1 with `is_delta`).
    pub radiance: Vec3,
    /// Density per steradian at the shaded point.
    pub pdf: f32,
    /// A point light: only next-event estimation can reach it (no MIS with BSDF samples).
    pub is_delta: bool,
}

/// A light source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Emitter {
    Point {
        position: Vec3,
        intensity: Vec3,
    },
    /// The parallelogram `corner + s edge_u + t edge_v`, `s, t` in `[0, 1]`, emitting on the
    /// side of `edge_u × edge_v`.
    Quad {
        corner: Vec3,
        edge_u: Vec3,
        edge_v: Vec3,
        radiance: Vec3,
    },
    /// A disc emitting on the side of `normal` (unit).
    Disc {
        centre: Vec3,
        normal: Vec3,
        radius: f32,
        radiance: Vec3,
    },
}

impl Emitter {
    /// The emitting area (0 for a point light).
    pub fn area(&self) -> f32 {
        match *self {
            Emitter::Point { .. } => 0.0,
            Emitter::Quad { edge_u, edge_v, .. } => edge_u.cross(edge_v).length(),
            Emitter::Disc { radius, .. } => PI * radius * radius,
        }
    }

    fn normal(&self) -> Vec3 {
        match *self {
            Emitter::Point { .. } => Vec3::ZERO,
            Emitter::Quad { edge_u, edge_v, .. } => edge_u.cross(edge_v).normalize_or_zero(),
            Emitter::Disc { normal, .. } => normal,
        }
    }

    fn radiance(&self) -> Vec3 {
        match *self {
            Emitter::Point { .. } => Vec3::ZERO,
            Emitter::Quad { radiance, .. } | Emitter::Disc { radiance, .. } => radiance,
        }
    }

    /// A point drawn on the emitter for the shaded point `at`, with `u` in `[0, 1)^2`
    /// (uniform over the area); `None` where it sends nothing towards `at`.
    pub fn sample(&self, at: Vec3, u: [f32; 2]) -> Option<EmitterSample> {
        let position = match *self {
            Emitter::Point {
                position,
                intensity,
            } => {
                let to = position - at;
                let d2 = to.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let distance = d2.sqrt();
                return Some(EmitterSample {
                    position,
                    direction: to / distance,
                    distance,
                    radiance: intensity / d2,
                    pdf: 1.0,
                    is_delta: true,
                });
            }
            Emitter::Quad {
                corner,
                edge_u,
                edge_v,
                ..
            } => corner + u[0] * edge_u + u[1] * edge_v,
            Emitter::Disc {
                centre,
                normal,
                radius,
                ..
            } => {
                let (t, b) = orthonormal_basis(normal);
                let r = radius * u[0].sqrt();
                let phi = 2.0 * PI * u[1];
                centre + r * (phi.cos() * t + phi.sin() * b)
            }
        };
        let to = position - at;
        let d2 = to.length_squared();
        let distance = d2.sqrt();
        if distance <= 0.0 {
            return None;
        }
        let direction = to / distance;
        let cos_light = -direction.dot(self.normal());
        if cos_light <= 0.0 {
            return None;
        }
        Some(EmitterSample {
            position,
            direction,
            distance,
            radiance: self.radiance(),
            pdf: d2 / (self.area() * cos_light),
            is_delta: false,
        })
    }

    /// The density [`Emitter::sample`] gives, per steradian at `at`, to the point `on` of the
    /// emitter that a ray from `at` hit (0 for a point light, which no ray hits).
    pub fn pdf(&self, at: Vec3, on: Vec3) -> f32 {
        if matches!(self, Emitter::Point { .. }) {
            return 0.0;
        }
        let to = on - at;
        let d2 = to.length_squared();
        let cos_light = -to.normalize_or_zero().dot(self.normal());
        if cos_light <= 0.0 || d2 <= 0.0 {
            return 0.0;
        }
        d2 / (self.area() * cos_light)
    }
}

impl Emitter {
    /// Whether the emitter sends light along unit `direction` (towards where it points).
    pub fn emits_along(&self, direction: Vec3) -> bool {
        direction.dot(self.normal()) > 0.0
    }

    /// The ray parameter at which `origin + t direction` crosses the emitter's surface (either
    /// side), if it does at `t > 0`; `None` for point lights, which no ray hits.
    pub fn intersect(&self, origin: Vec3, direction: Vec3) -> Option<f32> {
        let (anchor, n) = match *self {
            Emitter::Point { .. } => return None,
            Emitter::Quad { corner, .. } => (corner, self.normal()),
            Emitter::Disc { centre, normal, .. } => (centre, normal),
        };
        let denom = n.dot(direction);
        if denom == 0.0 || !denom.is_finite() {
            return None;
        }
        let t = n.dot(anchor - origin) / denom;
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        let q = origin + t * direction - anchor;
        let inside = match *self {
            Emitter::Quad { edge_u, edge_v, .. } => {
                // Coordinates along the (possibly skewed) edges.
                let (bu, bv) = (edge_v.cross(n), n.cross(edge_u));
                let s = q.dot(bu) / edge_u.dot(bu);
                let r = q.dot(bv) / edge_v.dot(bv);
                (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&r)
            }
            Emitter::Disc { radius, .. } => q.length_squared() <= radius * radius,
            Emitter::Point { .. } => false,
        };
        inside.then_some(t)
    }

    /// The radiance the emitter sends along unit `direction` from a point the ray hit (0 from
    /// its back and for point lights).
    pub fn radiance_along(&self, direction: Vec3) -> Vec3 {
        if self.emits_along(direction) {
            self.radiance()
        } else {
            Vec3::ZERO
        }
    }
}
