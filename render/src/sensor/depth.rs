//! The sensor depth image: exact z-depth plus the artefacts of `[sensor.depth]`.
//!
//! Per output pixel, in this order:
//! 1. lateral jitter: the pixel reads the exact depth of a neighbour offset by a Gaussian
//!    shift of `lateral_sigma_px`, rounded to whole pixels (nearest neighbour, so no depth
//!    between two surfaces is invented; the missing-depth rules below make the flying pixels);
//! 2. missing depth (written 0): no surface, out of `range_mm`, the angle between the view ray
//!    and the surface normal (the interpolated shading normal) above `grazing_dropout_deg`, a
//!    3x3 window whose max - min exceeds `edge_dropout_mm` (pixels without depth are left out
//!    of the window), and at random with `dropout_probability`;
//! 3. axial Gaussian noise `sigma(z) = sigma_at_1m_mm * (z / 1 m)^sigma_z_exponent`; the
//!    `kinect` model adds Nguyen et al.'s grazing term above 60 degrees and quantises
//!    disparity to 1/8 px with a 75 mm baseline;
//! 4. rounding to multiples of `quantisation_mm`.
//!
//! The ground truth (masks, poses, visibility) is computed from the exact G-buffer and is
//! never affected; only the returned image is noisy.

use glam::{Affine3A, Vec3};
use rayon::prelude::*;
use scenes::preset::{DepthNoiseModel, DepthSensor};
use scenes::{Error, Result};

use super::check;
use crate::camera::Camera;
use crate::gbuffer::{GBuffer, shading_normal};
use crate::scene::ShadingInstance;
use crate::shade::sampler::{Sampler, hash3};

/// Structured-light baseline of the Kinect v1 model, mm.
const KINECT_BASELINE_MM: f64 = 75.0;
/// Kinect v1 disparity resolution, pixels.
const KINECT_DISPARITY_STEP_PX: f64 = 1.0 / 8.0;
/// Separates this module's random numbers from other users of the same view seed.
const PURPOSE: u64 = 0x6465_7074_685f_6e7a;

fn validate(s: &DepthSensor) -> Result<()> {
    check("depth.sigma_at_1m_mm", s.sigma_at_1m_mm, 0.0)?;
    check("depth.sigma_z_exponent", s.sigma_z_exponent, 0.0)?;
    check("depth.lateral_sigma_px", s.lateral_sigma_px, 0.0)?;
    check("depth.grazing_dropout_deg", s.grazing_dropout_deg, 0.0)?;
    check("depth.edge_dropout_mm", s.edge_dropout_mm, 0.0)?;
    check("depth.quantisation_mm", s.quantisation_mm, 0.0)?;
    check("depth.dropout_probability", s.dropout_probability, 0.0)?;
    if s.dropout_probability > 1.0 {
        return Err(Error::Invalid(format!(
            "sensor parameter depth.dropout_probability must be in [0, 1], got {}",
            s.dropout_probability
        )));
    }
    Ok(())
}

/// The angle (rad) between the view ray of pixel `(u, v)` and the surface normal there, or
/// `None` without a usable hit.
fn view_angle(
    g: &GBuffer,
    instances: &[ShadingInstance],
    camera: &Camera,
    c2w: &Affine3A,
    u: u32,
    v: u32,
) -> Option<f64> {
    let hit = g.hits[g.index(u, v)]?;
    let inst = instances.get(hit.instance as usize)?;
    let mesh = inst.mesh;
    let tri = mesh.triangles.get(hit.triangle as usize)?;
    let dir = Vec3::from(camera.ray(c2w, u as f64, v as f64).direction).normalize_or_zero();
    let n = if mesh.normals.len() == mesh.positions.len() {
        shading_normal(mesh, &hit, &inst.model_to_world, dir)
    } else {
        let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize]);
        inst.model_to_world
            .transform_vector3((p1 - p0).cross(p2 - p0))
            .normalize_or_zero()
    };
    if n == Vec3::ZERO {
        return None;
    }
    Some((n.dot(dir).abs().min(1.0) as f64).acos())
}

/// The max - min of the nonzero depths in the 3x3 window around `(u, v)`.
fn window_spread(g: &GBuffer, u: u32, v: u32) -> f32 {
    let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
    for y in v.saturating_sub(1)..=(v + 1).min(g.height - 1) {
        for x in u.saturating_sub(1)..=(u + 1).min(g.width - 1) {
            let z = g.depth_mm[g.index(x, y)];
            if z > 0.0 {
                lo = lo.min(z);
                hi = hi.max(z);
            }
        }
    }
    if hi > 0.0 { hi - lo } else { 0.0 }
}

/// The sensor depth image (mm, row-major, 0 = missing) for the exact depth in `gbuffer`,
/// traced with `camera` over the scene whose instances are `instances`. With a clean
/// `sensor` this is `gbuffer.depth_mm` unchanged. Deterministic from `seed`.
pub fn noisy_depth(
    gbuffer: &GBuffer,
    instances: &[ShadingInstance],
    camera: &Camera,
    sensor: &DepthSensor,
    seed: u64,
) -> Result<Vec<f32>> {
    validate(sensor)?;
    let k = &camera.intrinsics;
    let (w, h) = (gbuffer.width, gbuffer.height);
    if (k.width, k.height) != (w, h)
        || gbuffer.depth_mm.len() != w as usize * h as usize
        || gbuffer.hits.len() != gbuffer.depth_mm.len()
    {
        return Err(Error::Invalid(format!(
            "G-buffer of {w}x{h} does not match the {}x{} camera",
            k.width, k.height
        )));
    }
    if sensor.is_clean() || w == 0 || h == 0 {
        return Ok(gbuffer.depth_mm.clone());
    }
    let c2w = camera.camera_to_world();
    let seed = hash3(seed, PURPOSE, 0);
    let kinect = sensor.noise == DepthNoiseModel::Kinect;
    let need_angle = sensor.grazing_dropout_deg < 90.0 || kinect;
    let grazing = sensor.grazing_dropout_deg.to_radians();
    let mut out = vec![0.0f32; gbuffer.depth_mm.len()];
    out.par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(v, row)| {
            for (u, px) in row.iter_mut().enumerate() {
                let i = v * w as usize + u;
                let mut rng = Sampler::new(seed, i as u64, 0);
                // Only the numbers an effect needs are drawn (transcendentals dominate the
                // cost); the stream is still a pure function of (seed, pixel, settings).
                let (mut su, mut sv) = (u as u32, v as u32);
                if sensor.lateral_sigma_px > 0.0 {
                    let (gu, gv) = rng.gaussian_pair();
                    let s = sensor.lateral_sigma_px;
                    su = (u as f64 + gu * s).round().clamp(0.0, (w - 1) as f64) as u32;
                    sv = (v as f64 + gv * s).round().clamp(0.0, (h - 1) as f64) as u32;
                }
                let drop = if sensor.dropout_probability > 0.0 {
                    rng.next_f64()
                } else {
                    1.0
                };
                let noise = if sensor.noise != DepthNoiseModel::None {
                    rng.gaussian()
                } else {
                    0.0
                };
                let z = gbuffer.depth_mm[gbuffer.index(su, sv)] as f64;
                *px = sensor_value(
                    z,
                    sensor,
                    drop,
                    noise,
                    k.fx,
                    || {
                        need_angle
                            .then(|| view_angle(gbuffer, instances, camera, &c2w, su, sv))
                            .flatten()
                    },
                    grazing,
                    || window_spread(gbuffer, su, sv),
                );
            }
        });
    Ok(out)
}

/// One pixel's sensor depth from its exact depth `z` (mm) and its random numbers.
#[allow(clippy::too_many_arguments)]
fn sensor_value(
    z: f64,
    s: &DepthSensor,
    drop: f64,
    noise: f64,
    fx: f64,
    angle: impl FnOnce() -> Option<f64>,
    grazing: f64,
    spread: impl FnOnce() -> f32,
) -> f32 {
    if z.is_nan() || z <= 0.0 {
        return 0.0;
    }
    if let Some(r) = &s.range_mm
        && (z < r.min || z > r.max)
    {
        return 0.0;
    }
    if drop < s.dropout_probability {
        return 0.0;
    }
    if s.edge_dropout_mm > 0.0 && spread() as f64 > s.edge_dropout_mm {
        return 0.0;
    }
    let theta = angle();
    if s.grazing_dropout_deg < 90.0 && theta.is_some_and(|t| t > grazing) {
        return 0.0;
    }
    let mut d = z;
    if s.noise != DepthNoiseModel::None {
        let zm = z / 1000.0;
        let mut sigma = s.sigma_at_1m_mm * zm.powf(s.sigma_z_exponent);
        if s.noise == DepthNoiseModel::Kinect
            && let Some(t) = theta
        {
            // Nguyen et al. 2012: the axial noise grows steeply towards grazing angles.
            let t = t.min(89.9f64.to_radians());
            if t > 60f64.to_radians() {
                let rest = std::f64::consts::FRAC_PI_2 - t;
                sigma += 0.1 * t * t / (zm.sqrt() * rest * rest);
            }
        }
        d += sigma * noise;
        if s.noise == DepthNoiseModel::Kinect && d > 0.0 && fx > 0.0 {
            let fb = fx * KINECT_BASELINE_MM;
            let disparity = (fb / d / KINECT_DISPARITY_STEP_PX).round() * KINECT_DISPARITY_STEP_PX;
            d = if disparity > 0.0 { fb / disparity } else { 0.0 };
        }
    }
    if s.quantisation_mm > 0.0 {
        d = (d / s.quantisation_mm).round() * s.quantisation_mm;
    }
    if d > 0.0 && d.is_finite() {
        d as f32
    } else {
        0.0
    }
}
