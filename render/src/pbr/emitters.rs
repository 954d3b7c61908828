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
    /// The area emitter's surface with its normal, area and edge basis computed (`None` for
    /// a point light): what every query of it reads.
    pub fn shape(&self) -> Option<AreaShape> {
        let (anchor, normal, area, extent, radiance) = match *self {
            Emitter::Point { .. } => return None,
            Emitter::Quad {
                corner,
                edge_u,
                edge_v,
                radiance,
            } => {
                let n = edge_u.cross(edge_v).normalize_or_zero();
                // Coordinates along the (possibly skewed) edges: the dual basis in the plane.
                let (bu, bv) = (edge_v.cross(n), n.cross(edge_u));
                (
                    corner,
                    n,
                    edge_u.cross(edge_v).length(),
                    Extent::Quad {
                        edge_u,
                        edge_v,
                        dual_u: bu / edge_u.dot(bu),
                        dual_v: bv / edge_v.dot(bv),
                    },
                    radiance,
                )
            }
            Emitter::Disc {
                centre,
                normal,
                radius,
                radiance,
            } => {
                let (t, b) = orthonormal_basis(normal);
                (
                    centre,
                    normal,
                    PI * radius * radius,
                    Extent::Disc { t, b, radius },
                    radiance,
                )
            }
        };
        Some(AreaShape {
            anchor,
            normal,
            area,
            extent,
            radiance,
        })
    }

    /// The emitting area (0 for a point light).
    pub fn area(&self) -> f32 {
        self.shape().map_or(0.0, |s| s.area)
    }

    /// A point drawn on the emitter for the shaded point `at`, with `u` in `[0, 1)^2`
    /// (uniform over the area); `None` where it sends nothing towards `at`.
    pub fn sample(&self, at: Vec3, u: [f32; 2]) -> Option<EmitterSample> {
        match *self {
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
                Some(EmitterSample {
                    position,
                    direction: to / distance,
                    distance,
                    radiance: intensity / d2,
                    pdf: 1.0,
                    is_delta: true,
                })
            }
            _ => self.shape()?.sample(at, u),
        }
    }

    /// The density [`Emitter::sample`] gives, per steradian at `at`, to the point `on` of the
    /// emitter that a ray from `at` hit (0 for a point light, which no ray hits).
    pub fn pdf(&self, at: Vec3, on: Vec3) -> f32 {
        self.shape().map_or(0.0, |s| s.pdf(at, on))
    }

    /// Whether the emitter sends light along unit `direction` (towards where it points).
    pub fn emits_along(&self, direction: Vec3) -> bool {
        self.shape().is_some_and(|s| s.emits_along(direction))
    }

    /// The ray parameter at which `origin + t direction` crosses the emitter's surface (either
    /// side), if it does at `t > 0`; `None` for point lights, which no ray hits.
    pub fn intersect(&self, origin: Vec3, direction: Vec3) -> Option<f32> {
        self.shape()?.intersect(origin, direction)
    }

    /// The radiance the emitter sends along unit `direction` from a point the ray hit (0 from
    /// its back and for point lights).
    pub fn radiance_along(&self, direction: Vec3) -> Vec3 {
        self.shape()
            .map_or(Vec3::ZERO, |s| s.radiance_along(direction))
    }
}

/// Where on its plane an area emitter extends.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Extent {
    /// `dual_u` and `dual_v` give a plane point's coordinates along the edges.
    Quad {
        edge_u: Vec3,
        edge_v: Vec3,
        dual_u: Vec3,
        dual_v: Vec3,
    },
    /// `t` and `b` span the disc's plane.
    Disc { t: Vec3, b: Vec3, radius: f32 },
}

/// A quad or disc emitter, prepared by [`Emitter::shape`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaShape {
    /// The quad's corner or the disc's centre.
    anchor: Vec3,
    /// Unit; the side it emits on.
    normal: Vec3,
    area: f32,
    extent: Extent,
    radiance: Vec3,
}

impl AreaShape {
    /// See [`Emitter::sample`].
    pub fn sample(&self, at: Vec3, u: [f32; 2]) -> Option<EmitterSample> {
        let position = match self.extent {
            Extent::Quad { edge_u, edge_v, .. } => self.anchor + u[0] * edge_u + u[1] * edge_v,
            Extent::Disc { t, b, radius } => {
                let r = radius * u[0].sqrt();
                let phi = 2.0 * PI * u[1];
                self.anchor + r * (phi.cos() * t + phi.sin() * b)
            }
        };
        let to = position - at;
        let d2 = to.length_squared();
        let distance = d2.sqrt();
        if distance <= 0.0 {
            return None;
        }
        let direction = to / distance;
        let cos_light = -direction.dot(self.normal);
        if cos_light <= 0.0 {
            return None;
        }
        Some(EmitterSample {
            position,
            direction,
            distance,
            radiance: self.radiance,
            pdf: d2 / (self.area * cos_light),
            is_delta: false,
        })
    }

    /// See [`Emitter::pdf`].
    pub fn pdf(&self, at: Vec3, on: Vec3) -> f32 {
        let to = on - at;
        let d2 = to.length_squared();
        let cos_light = -to.normalize_or_zero().dot(self.normal);
        if cos_light <= 0.0 || d2 <= 0.0 {
            return 0.0;
        }
        d2 / (self.area * cos_light)
    }

    /// See [`Emitter::emits_along`].
    pub fn emits_along(&self, direction: Vec3) -> bool {
        direction.dot(self.normal) > 0.0
    }

    /// See [`Emitter::intersect`].
    pub fn intersect(&self, origin: Vec3, direction: Vec3) -> Option<f32> {
        let n = self.normal;
        let denom = n.dot(direction);
        if denom == 0.0 || !denom.is_finite() {
            return None;
        }
        let t = n.dot(self.anchor - origin) / denom;
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        let q = origin + t * direction - self.anchor;
        let inside = match self.extent {
            Extent::Quad { dual_u, dual_v, .. } => {
                let (s, r) = (q.dot(dual_u), q.dot(dual_v));
                (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&r)
            }
            Extent::Disc { radius, .. } => q.length_squared() <= radius * radius,
        };
        inside.then_some(t)
    }

    /// See [`Emitter::radiance_along`].
    pub fn radiance_along(&self, direction: Vec3) -> Vec3 {
        if self.emits_along(direction) {
            self.radiance
        } else {
            Vec3::ZERO
        }
    }
}
