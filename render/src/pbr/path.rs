//! Unidirectional path tracing: next-event estimation towards one light per vertex, BSDF
//! sampling for the continuation, both combined by multiple importance sampling (the power
//! heuristic), Russian roulette and a maximum path depth.
//!
//! The depth counts segments as Mitsuba 3's `path` integrator does: 1 renders only what the
//! camera sees emitting (lights, environment), 2 adds direct light, each further step one more
//! bounce. Russian roulette starts at segment `rr_depth` and keeps a path with probability
//! `min(max(throughput), 0.95)`, as Mitsuba's does.
//!
//! Every pixel sample is one camera ray through a point drawn uniformly over the pixel (a box
//! filter), and every number a path draws comes from the pixel's Owen-scrambled Sobol sequences
//! ([`super::sobol`]) keyed by (seed, pixel), with a fixed dimension group per purpose and
//! bounce, so the image is the same for any thread count, shard split or resume.
//!
//! Camera rays go in packets through the scene's two-level accelerator and its screen tiles;
//! every other ray goes alone through the scene's [`WorldBvh`].
//!
//! Surfaces: the glTF metallic-roughness model ([`super::principled`]) with the base colour
//! of the mesh (texture, vertex colour or flat colour, times the material's tint), two-sided
//! like the direct shader's. Emitters are opaque one-sided surfaces, black from the back.

use glam::{Vec3, Vec3A};
use obvhs::ray::Ray;
use rayon::prelude::*;
use scenes::{Error, Result};

use super::light_set::LightSet;
use super::principled::MetallicRoughness;
use super::sobol::PixelSampler;
use crate::accel::{
    Hit, LANES, PACKET_ROWS, RayPacket, SceneAccel, ScreenBins, WorldBvh, band_blocks,
};
use crate::compose::rng::hash;
use crate::gbuffer::{SurfaceGeometry, surface_at};
use crate::scene::{ShadingInstance, View, check_shading_instances};
use crate::shade::lights::orthonormal_basis;
use crate::shade::material::albedo;

/// The longest path [`PathSettings::max_depth`] may ask for.
pub const MAX_DEPTH: u32 = scenes::preset::MAX_PATH_DEPTH;

/// How the path tracer renders a view.
#[derive(Debug, Clone, PartialEq)]
pub struct PathSettings {
    /// Paths per pixel, >= 1.
    pub samples_per_pixel: u32,
    /// Segments per path (Mitsuba's `max_depth`), 1 to [`MAX_DEPTH`].
    pub max_depth: u32,
    /// The segment from which Russian roulette may end a path (Mitsuba's `rr_depth`).
    pub rr_depth: u32,
    /// Linear gain on the whole image, >= 0.
    pub exposure: f32,
    /// Radiance of camera rays that hit nothing; `None` shows the environment.
    pub background: Option<Vec3>,
    /// sRGB base colour of meshes that have neither texture nor vertex colours.
    pub flat_colour: [u8; 3],
}

impl Default for PathSettings {
    fn default() -> Self {
        PathSettings {
            samples_per_pixel: 16,
            max_depth: 4,
            rr_depth: 5,
            exposure: 1.0,
            background: None,
            flat_colour: [180, 180, 180],
        }
    }
}

impl PathSettings {
    /// The settings a preset's `[render]` table asks for; the rest keep their defaults.
    pub fn from_preset(render: &scenes::preset::Render) -> Self {
        PathSettings {
            samples_per_pixel: render.samples_per_pixel.max(1),
            max_depth: render.max_depth,
            ..Default::default()
        }
    }

    fn validate(&self) -> Result<()> {
        if self.samples_per_pixel == 0 {
            return Err(Error::Invalid(
                "path tracing: samples_per_pixel is 0; expected at least 1".into(),
            ));
        }
        if !(1..=MAX_DEPTH).contains(&self.max_depth) {
            return Err(Error::Invalid(format!(
                "path tracing: max_depth is {}; expected 1 to {MAX_DEPTH}",
                self.max_depth
            )));
        }
        if !(self.exposure.is_finite() && self.exposure >= 0.0) {
            return Err(Error::Invalid(format!(
                "path tracing: exposure must be finite and >= 0, got {}",
                self.exposure
            )));
        }
        Ok(())
    }
}

/// Everything a path reads.
struct Context<'a> {
    world: &'a WorldBvh,
    instances: &'a [ShadingInstance<'a>],
    lights: &'a LightSet,
    settings: &'a PathSettings,
}

/// Renders every pixel of `view`: linear RGB, row-major, `width * height` of its camera.
/// Camera rays go through `accel`, the rest of each path through `world` (built from
/// `accel`); `instances[i]` must describe the accelerator's instance `i`; `lights` are the
/// view's (see [`LightSet::from_view`]). Deterministic from `seed` for any thread count.
pub fn render_view(
    accel: &SceneAccel,
    world: &WorldBvh,
    instances: &[ShadingInstance],
    view: &View,
    lights: &LightSet,
    settings: &PathSettings,
    seed: u64,
) -> Result<Vec<Vec3>> {
    render_view_counted(accel, world, instances, view, lights, settings, seed)
        .map(|(image, _)| image)
}

/// What a rendered view cost.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PathStats {
    /// Camera paths (pixels times samples).
    pub paths: u64,
    /// Rays traced through the scene's BVH: closest-hit and shadow rays.
    pub rays: u64,
}

impl std::ops::Add for PathStats {
    type Output = PathStats;
    fn add(self, o: PathStats) -> PathStats {
        PathStats {
            paths: self.paths + o.paths,
            rays: self.rays + o.rays,
        }
    }
}

/// [`render_view`] with the paths and rays it traced.
pub fn render_view_counted(
    accel: &SceneAccel,
    world: &WorldBvh,
    instances: &[ShadingInstance],
    view: &View,
    lights: &LightSet,
    settings: &PathSettings,
    seed: u64,
) -> Result<(Vec<Vec3>, PathStats)> {
    settings.validate()?;
    check_shading_instances(instances, accel)?;
    if world.instance_count() != accel.instances().len() {
        return Err(Error::Invalid(format!(
            "path tracing: the world BVH holds {} instances, the scene {}; expected the tree \
             built from this scene",
            world.instance_count(),
            accel.instances().len()
        )));
    }
    let ctx = Context {
        world,
        instances,
        lights,
        settings,
    };
    let camera = &view.camera;
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    let c2w = camera.camera_to_world();
    let mut out = vec![Vec3::ZERO; w as usize * h as usize];
    if w == 0 {
        return Ok((out, PathStats::default()));
    }
    let spp = settings.samples_per_pixel;
    let scale = settings.exposure / spp as f32;
    let bins = ScreenBins::new(accel, camera);
    // Pixels go in blocks of PACKET_COLS x PACKET_ROWS: the block's camera rays of one sample
    // index are one packet through the screen tiles' candidate lists; the rest of each path
    // goes alone.
    let stats = out
        .par_chunks_mut((w * PACKET_ROWS) as usize)
        .enumerate()
        .map(|(band, rows)| {
            let v0 = band as u32 * PACKET_ROWS;
            let band_rows = (rows.len() / w as usize) as u32;
            let mut rays = 0u64;
            for (u0, block) in band_blocks(w, v0, band_rows) {
                let mut pixels: Vec<_> = block
                    .map(|(u, v)| {
                        let i = u64::from(v) * u64::from(w) + u64::from(u);
                        (u, v, PixelSampler::new(hash(&[seed, i])), Vec3::ZERO)
                    })
                    .collect();
                let mut camera_rays = Vec::with_capacity(LANES);
                for s in 0..spp {
                    camera_rays.clear();
                    for (u, v, sampler, _) in &pixels {
                        let jitter = sampler.get4(s, 0);
                        camera_rays.push(camera.ray(
                            &c2w,
                            f64::from(*u) + f64::from(jitter[0]) - 0.5,
                            f64::from(*v) + f64::from(jitter[1]) - 0.5,
                        ));
                    }
                    let hits = bins.closest_packet(accel, u0, v0, &RayPacket::new(&camera_rays));
                    rays += camera_rays.len() as u64;
                    for ((_, _, sampler, sum), (ray, hit)) in
                        pixels.iter_mut().zip(camera_rays.iter().zip(hits))
                    {
                        let radiance = trace(&ctx, ray, hit, sampler, s, &mut rays);
                        // A non-finite sample (a degenerate triangle's normal) would spoil
                        // the pixel; it is dropped.
                        if radiance.is_finite() {
                            *sum += radiance;
                        }
                    }
                }
                for (u, v, _, sum) in &pixels {
                    rows[((v - v0) * w + u) as usize] = *sum * scale;
                }
            }
            PathStats {
                paths: rows.len() as u64 * u64::from(spp),
                rays,
            }
        })
        .reduce(PathStats::default, |a, b| a + b);
    Ok((out, stats))
}

/// The power heuristic with exponent 2 for a sample drawn with density `a` against `b`.
#[inline]
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

/// The local shading frame at a surface point: `z` is the shading normal turned towards the
/// ray (the geometric normal where the shading one faces away).
struct ShadingFrame {
    t: Vec3,
    b: Vec3,
    n: Vec3,
}

impl ShadingFrame {
    fn new(surface: &SurfaceGeometry, towards_viewer: Vec3) -> ShadingFrame {
        let n = if surface.shading.dot(towards_viewer) > 0.0 {
            surface.shading
        } else {
            surface.geometric
        };
        let (t, b) = orthonormal_basis(n);
        ShadingFrame { t, b, n }
    }

    fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.t), v.dot(self.b), v.dot(self.n))
    }

    fn to_world(&self, v: Vec3) -> Vec3 {
        self.t * v.x + self.b * v.y + self.n * v.z
    }
}

/// The radiance one path from the camera ray `camera_ray`, whose closest hit is `camera_hit`,
/// carries back (before exposure). `rays` counts the BVH queries.
fn trace(
    ctx: &Context,
    camera_ray: &Ray,
    camera_hit: Option<Hit>,
    sampler: &PixelSampler,
    s: u32,
    rays: &mut u64,
) -> Vec3 {
    let settings = ctx.settings;
    let mut radiance = Vec3::ZERO;
    let mut throughput = Vec3::ONE;
    let mut origin = Vec3::from(camera_ray.origin);
    let camera_dir = Vec3::from(camera_ray.direction);
    let mut dir = camera_dir.normalize_or_zero();
    // The density the previous vertex's BSDF drew `dir` with (MIS against light sampling).
    let mut bsdf_pdf = 0.0f32;
    for bounce in 0..settings.max_depth {
        // The camera ray is traced already, with its z = 1 direction (its `t` is z-depth).
        let (ray, hit, t_scale) = if bounce == 0 {
            (*camera_ray, camera_hit, camera_dir.length())
        } else {
            let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, f32::INFINITY);
            *rays += 1;
            (ray, ctx.world.closest(&ray), 1.0)
        };
        let t_surface = hit.map_or(f32::INFINITY, |h| h.t * t_scale);
        if let Some(e) = ctx.lights.hit(origin, dir, t_surface) {
            let weight = if bounce == 0 {
                1.0
            } else {
                let on = origin + dir * e.t;
                power_heuristic(bsdf_pdf, ctx.lights.emitter_pdf(e.emitter, origin, on))
            };
            return radiance + throughput * e.radiance * weight;
        }
        let Some(hit) = hit else {
            let escaped = match (bounce, settings.background) {
                (0, Some(background)) => background,
                (0, None) => ctx.lights.environment_radiance(dir),
                _ => {
                    let weight = power_heuristic(bsdf_pdf, ctx.lights.environment_pdf(dir));
                    ctx.lights.environment_radiance(dir) * weight
                }
            };
            return radiance + throughput * escaped;
        };
        // The next segment would be segment `bounce + 2`.
        if bounce + 1 >= settings.max_depth {
            break;
        }
        let Some(instance) = ctx.instances.get(hit.instance as usize) else {
            break;
        };
        let Some(surface) = surface_at(instance, &ray, &hit) else {
            break;
        };
        let material = material_at(instance, &hit, settings.flat_colour);
        let frame = ShadingFrame::new(&surface, -dir);
        let Some(bsdf) = material.at(frame.to_local(-dir)) else {
            break;
        };
        let u = sampler.get4(s, 1 + 2 * bounce);
        let u_next = sampler.get4(s, 2 + 2 * bounce);

        // Next-event estimation. A light behind the true surface cannot reach it, whatever
        // the shading normal says.
        if let Some(light) = ctx.lights.sample(surface.origin, u[0], [u[1], u[2]])
            && light.direction.dot(surface.geometric) > 0.0
        {
            let wi = frame.to_local(light.direction);
            let (f, pdf) = bsdf.eval_pdf(wi);
            let visible = f != Vec3::ZERO && {
                *rays += 1;
                !ctx.lights.occluded(ctx.world, surface.origin, &light)
            };
            if visible {
                let weight = if light.is_delta {
                    1.0
                } else {
                    power_heuristic(light.pdf, pdf)
                };
                radiance += throughput * f * light.radiance * (wi.z * weight / light.pdf);
            }
        }

        // The continuation.
        let Some(sample) = bsdf.sample(u[3], [u_next[0], u_next[1]]) else {
            break;
        };
        let next = frame.to_world(sample.wi).normalize_or_zero();
        if next.dot(surface.geometric) <= 0.0 {
            break;
        }
        throughput *= sample.weight;
        bsdf_pdf = sample.pdf;
        if bounce + 2 >= settings.rr_depth {
            let keep = throughput.max_element().min(0.95);
            if u_next[2] >= keep {
                break;
            }
            throughput /= keep;
        }
        if bounce + 2 >= settings.max_depth {
            // The last segment only adds the light it reaches directly: an emitter or the
            // environment, unless something is in the way (cheaper than a closest hit).
            return radiance + throughput * last_segment(ctx, surface.origin, next, bsdf_pdf, rays);
        }
        origin = surface.origin;
        dir = next;
    }
    radiance
}

/// The MIS-weighted light that the ray from `origin` along unit `dir` (drawn by the BSDF with
/// density `bsdf_pdf`) finds directly: the nearest emitter if no surface is before it, else
/// the environment if no surface is in the way. The same as tracing the closest hit and
/// reading its emission.
fn last_segment(ctx: &Context, origin: Vec3, dir: Vec3, bsdf_pdf: f32, rays: &mut u64) -> Vec3 {
    let lights = ctx.lights;
    let (reach, light, light_pdf) = match lights.hit(origin, dir, f32::INFINITY) {
        Some(e) => {
            if e.radiance == Vec3::ZERO {
                return Vec3::ZERO;
            }
            let pdf = lights.emitter_pdf(e.emitter, origin, origin + dir * e.t);
            (e.t, e.radiance, pdf)
        }
        None if lights.environment().is_some() => (
            f32::INFINITY,
            lights.environment_radiance(dir),
            lights.environment_pdf(dir),
        ),
        None => return Vec3::ZERO,
    };
    *rays += 1;
    let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, reach);
    if ctx.world.occluded(&ray) {
        return Vec3::ZERO;
    }
    light * power_heuristic(bsdf_pdf, light_pdf)
}

/// The surface model of `instance` at `hit`.
fn material_at(instance: &ShadingInstance, hit: &Hit, flat: [u8; 3]) -> MetallicRoughness {
    let base = albedo(
        instance.mesh,
        hit.triangle as usize,
        hit.uv.x,
        hit.uv.y,
        flat,
        &instance.material,
    );
    MetallicRoughness::from_scene(base, &instance.material)
}
