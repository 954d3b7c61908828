//! Ambient occlusion: the fraction of a cosine-weighted hemisphere that is open within a
//! short distance, which darkens the ambient term in creases and under objects the way the
//! emissive ceiling of BlenderProc's recipe would.

use glam::{Vec2, Vec3, Vec3A};
use obvhs::ray::Ray;

use super::lights::{LightStrata, SurfacePoint, orthonormal_basis};
use super::sampler::{Sampler, mix64, stratified};
use crate::accel::SceneAccel;

/// A cosine-weighted direction about unit `n` for a unit-square sample (Malley's method).
#[inline]
fn cosine_direction(n: Vec3, xi: Vec2) -> Vec3 {
    let r = xi.x.sqrt();
    let phi = std::f32::consts::TAU * xi.y;
    let (t, b) = orthonormal_basis(n);
    let z = (1.0 - xi.x).max(0.0).sqrt();
    t * (r * phi.cos()) + b * (r * phi.sin()) + n * z
}

/// The open fraction in `[0, 1]` from `rays` rays of length `distance_mm` (stratified over
/// the pixel's samples like the area-light points).
pub fn ambient_occlusion(
    accel: &SceneAccel,
    point: &SurfacePoint,
    rays: u32,
    distance_mm: f32,
    strata: &LightStrata,
    sampler: &mut Sampler,
) -> f32 {
    if rays == 0 || distance_mm.is_nan() || distance_mm <= 0.0 {
        return 1.0;
    }
    let count = strata.samples.max(1) * rays;
    let rotation = (mix64(strata.rotation ^ 0xa0a0_a0a0) % count as u64) as u32;
    let mut open = 0u32;
    for j in 0..rays {
        let stratum = (strata.sample * rays + j + rotation) % count;
        let mut d = cosine_direction(point.shading, stratified(stratum, count, sampler.next_2d()));
        // Directions below the true surface are mirrored up rather than counted as blocked,
        // so smooth shading normals do not darken silhouettes.
        let below = d.dot(point.geometric);
        if below < 0.0 {
            d -= point.geometric * (2.0 * below);
        }
        let ray = Ray::new(Vec3A::from(point.origin), Vec3A::from(d), 0.0, distance_mm);
        if !accel.occluded(&ray) {
            open += 1;
        }
    }
    open as f32 / rays as f32
}
