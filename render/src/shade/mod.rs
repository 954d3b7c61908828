//! RGB shading of one view: Lambert plus a Blinn-Phong highlight under point and area lights,
//! shadow rays, an ambient term with optional ambient occlusion, and supersampling.
//!
//! Entry points: [`shade_view`] (linear RGB per pixel) and [`tonemap::to_srgb8`] (8-bit
//! sRGB). Sample 0 of every pixel reuses the G-buffer's centre hit, so at one sample per pixel
//! a view costs its primary rays (already traced for depth and masks) plus one shadow ray per
//! light per pixel (more for area lights with [`ShadeSettings::area_light_samples`] > 1) plus
//! the AO rays if enabled. Further samples are stratified jittered positions inside the pixel.
//! Every random number comes from a hash of (seed, pixel, sample) ([`sampler`]), so the image
//! is identical for any thread count.
//!
//! Units: mm; light falloff and intensity as documented on [`crate::scene::Light`]: linear 1
//! is full scale, which [`tonemap::to_srgb8`] maps to byte 255.

pub mod ao;
pub mod lights;
pub mod material;
pub mod sampler;
pub mod tonemap;

use glam::Vec3;
use obvhs::ray::Ray;
use rayon::prelude::*;
use scenes::{Error, Result};

use crate::accel::{Hit, LANES, PACKET_ROWS, RayPacket, SceneAccel, band_blocks};
use crate::gbuffer::{GBuffer, surface_at};
use crate::scene::{ShadingInstance, View, check_shading_instances};
use lights::{LightStrata, SurfacePoint};
use material::Brdf;
use sampler::{Sampler, hash3, stratified};

pub use tonemap::to_srgb8;

/// How a view is shaded.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadeSettings {
    /// Rays per pixel; sample 0 is the G-buffer's centre ray. 0 is treated as 1.
    pub samples_per_pixel: u32,
    /// Trace shadow rays towards the lights (otherwise every light reaches every point).
    pub shadows: bool,
    /// Darken the ambient term by ambient occlusion.
    pub ambient_occlusion: bool,
    /// AO rays per pixel sample.
    pub ao_rays: u32,
    /// Length of AO rays, mm: occluders farther than this do not darken.
    pub ao_distance_mm: f32,
    /// Shadow rays per area light per pixel sample (point lights always take one).
    pub area_light_samples: u32,
    /// Linear gain on the whole image (before any sensor effects), >= 0.
    pub exposure: f32,
    /// Linear colour of pixels that hit nothing; `None` uses the view's ambient colour.
    pub background: Option<Vec3>,
    /// sRGB albedo of meshes that have neither texture nor vertex colours.
    pub flat_colour: [u8; 3],
}

impl Default for ShadeSettings {
    fn default() -> Self {
        ShadeSettings {
            samples_per_pixel: 1,
            shadows: true,
            ambient_occlusion: false,
            ao_rays: 4,
            ao_distance_mm: 60.0,
            area_light_samples: 1,
            exposure: 1.0,
            background: None,
            flat_colour: [180, 180, 180],
        }
    }
}

impl ShadeSettings {
    /// The settings a preset's `[render]` table asks for; the rest keep their defaults.
    pub fn from_preset(render: &scenes::preset::Render) -> Self {
        ShadeSettings {
            samples_per_pixel: render.samples_per_pixel.max(1),
            shadows: render.shadows,
            ambient_occlusion: render.ambient_occlusion,
            ..Default::default()
        }
    }

    fn validate(&self) -> Result<()> {
        if !(self.exposure.is_finite() && self.exposure >= 0.0) {
            return Err(Error::Invalid(format!(
                "shading exposure must be finite and >= 0, got {}",
                self.exposure
            )));
        }
        if self.ambient_occlusion && !(self.ao_distance_mm.is_finite() && self.ao_distance_mm > 0.0)
        {
            return Err(Error::Invalid(format!(
                "ambient-occlusion distance must be a positive number of mm, got {}",
                self.ao_distance_mm
            )));
        }
        Ok(())
    }
}

/// Everything one pixel's shading reads.
struct Context<'a> {
    accel: &'a SceneAccel<'a>,
    instances: &'a [ShadingInstance<'a>],
    view: &'a View,
    settings: &'a ShadeSettings,
    background: Vec3,
    seed: u64,
}

/// Shades every pixel of `view`: linear RGB, row-major, `gbuffer.width * gbuffer.height`
/// values. `gbuffer` must come from [`GBuffer::trace`] with `view.camera` on `accel`, and
/// `instances[i]` must describe the accelerator's instance `i`. Deterministic from `seed`
/// for any thread count. Errors name a size mismatch or an unusable setting.
pub fn shade_view(
    accel: &SceneAccel,
    instances: &[ShadingInstance],
    view: &View,
    gbuffer: &GBuffer,
    settings: &ShadeSettings,
    seed: u64,
) -> Result<Vec<Vec3>> {
    settings.validate()?;
    let k = &view.camera.intrinsics;
    let (w, h) = (gbuffer.width, gbuffer.height);
    if (k.width, k.height) != (w, h) || gbuffer.hits.len() != w as usize * h as usize {
        return Err(Error::Invalid(format!(
            "G-buffer of {w}x{h} ({} hits) does not match the view's {}x{} camera",
            gbuffer.hits.len(),
            k.width,
            k.height
        )));
    }
    check_shading_instances(instances, accel)?;
    let ctx = Context {
        accel,
        instances,
        view,
        settings,
        background: settings.background.unwrap_or(view.ambient),
        seed,
    };
    let c2w = view.camera.camera_to_world();
    let mut out = vec![Vec3::ZERO; gbuffer.hits.len()];
    if w == 0 {
        return Ok(out);
    }
    // Pixels are shaded in packet-sized blocks so that the blocks' shadow rays towards one light
    // sample go through the scene as one packet.
    out.par_chunks_mut((w * PACKET_ROWS) as usize)
        .enumerate()
        .for_each(|(band, rows)| {
            let v0 = band as u32 * PACKET_ROWS;
            let band_rows = (rows.len() / w as usize) as u32;
            let mut block = Block::default();
            for (_, pixels) in band_blocks(w, v0, band_rows) {
                block.clear();
                for (u, v) in pixels {
                    block.add_pixel(&ctx, gbuffer, &c2w, u, v);
                }
                block.trace_shadows(ctx.accel);
                for (k, &(u, v)) in block.pixels.iter().enumerate() {
                    rows[((v - v0) * w + u) as usize] = block.radiance(k, &ctx);
                }
            }
        });
    Ok(out)
}

/// A pixel sample's radiance with its shadow rays still open.
struct PendingSample {
    /// The radiance without direct light (all of it when `groups` is empty and not `lit`).
    base: Vec3,
    /// Whether direct light is added (false for the background and unshadeable hits).
    lit: bool,
    /// Its light samples and groups in the block's lists.
    samples: std::ops::Range<usize>,
    groups: std::ops::Range<usize>,
}

/// The pixels of one block, shaded up to their shadow rays, then resolved.
#[derive(Default)]
struct Block {
    pixels: Vec<(u32, u32)>,
    /// Per pixel, its pixel samples in `pending`.
    pixel_samples: Vec<std::ops::Range<usize>>,
    pending: Vec<PendingSample>,
    samples: Vec<lights::LightSample>,
    groups: Vec<lights::LightGroup>,
    blocked: Vec<bool>,
}

impl Block {
    fn clear(&mut self) {
        self.pixels.clear();
        self.pixel_samples.clear();
        self.pending.clear();
        self.samples.clear();
        self.groups.clear();
        self.blocked.clear();
    }

    /// Shades every sample of pixel `(u, v)` up to its shadow rays.
    fn add_pixel(&mut self, ctx: &Context, g: &GBuffer, c2w: &glam::Affine3A, u: u32, v: u32) {
        let i = g.index(u, v);
        let spp = ctx.settings.samples_per_pixel.max(1);
        let camera = &ctx.view.camera;
        // One word per pixel decorrelates the light and AO strata of neighbouring pixels.
        let rotation = hash3(ctx.seed, i as u64, u64::MAX);
        let first = self.pending.len();
        for s in 0..spp {
            let mut sampler = Sampler::new(ctx.seed, i as u64, s as u64);
            let (ray, hit) = if s == 0 {
                (camera.ray(c2w, u as f64, v as f64), g.hits[i])
            } else {
                let o = stratified(s - 1, spp - 1, sampler.next_2d()) - 0.5;
                let ray = camera.ray(c2w, u as f64 + o.x as f64, v as f64 + o.y as f64);
                (ray, ctx.accel.closest(&ray))
            };
            let strata = LightStrata {
                sample: s,
                samples: spp,
                per_sample: ctx.settings.area_light_samples.max(1),
                rotation,
            };
            let (samples0, groups0) = (self.samples.len(), self.groups.len());
            let (base, lit) = shade_hit(
                ctx,
                &ray,
                hit,
                &strata,
                &mut sampler,
                &mut self.samples,
                &mut self.groups,
            );
            self.pending.push(PendingSample {
                base,
                lit,
                samples: samples0..self.samples.len(),
                groups: groups0..self.groups.len(),
            });
        }
        self.pixels.push((u, v));
        self.pixel_samples.push(first..self.pending.len());
    }

    /// Traces the open shadow rays: the k-th light sample of every pixel in one packet.
    fn trace_shadows(&mut self, accel: &SceneAccel) {
        self.blocked = vec![false; self.samples.len()];
        let ranges: Vec<std::ops::Range<usize>> = self
            .pixel_samples
            .iter()
            .map(|p| {
                let (a, b) = (&self.pending[p.start], &self.pending[p.end - 1]);
                a.samples.start..b.samples.end
            })
            .collect();
        let longest = ranges.iter().map(|r| r.len()).max().unwrap_or(0);
        for k in 0..longest {
            let mut slots = [0usize; LANES];
            let mut rays = Vec::with_capacity(LANES);
            for r in &ranges {
                let j = r.start + k;
                if j < r.end
                    && let Some(ray) = self.samples[j].shadow
                {
                    slots[rays.len()] = j;
                    rays.push(ray);
                }
            }
            // A block has at most LANES pixels, so one packet holds them all.
            let hit = accel.occluded_packet(&RayPacket::new(&rays));
            for (&j, &h) in slots.iter().zip(&hit).take(rays.len()) {
                self.blocked[j] = h;
            }
        }
    }

    /// The finished radiance of the block's `k`-th pixel.
    fn radiance(&self, k: usize, ctx: &Context) -> Vec3 {
        let range = self.pixel_samples[k].clone();
        let spp = range.len().max(1);
        let mut sum = Vec3::ZERO;
        for p in &self.pending[range] {
            sum += if p.lit {
                p.base
                    + lights::resolve(
                        &self.samples[p.samples.clone()],
                        &self.groups[p.groups.clone()],
                        &self.blocked[p.samples.clone()],
                    )
            } else {
                p.base
            };
        }
        sum * (ctx.settings.exposure / spp as f32)
    }
}

/// The radiance along `ray`, whose closest hit is `hit`, without its direct light: that is
/// gathered into `samples` and `groups` with the shadow rays open. Returns the rest of the
/// radiance and whether direct light is to be added.
fn shade_hit(
    ctx: &Context,
    ray: &Ray,
    hit: Option<Hit>,
    strata: &LightStrata,
    sampler: &mut Sampler,
    samples: &mut Vec<lights::LightSample>,
    groups: &mut Vec<lights::LightGroup>,
) -> (Vec3, bool) {
    let Some(hit) = hit else {
        return (ctx.background, false);
    };
    let Some(inst) = ctx.instances.get(hit.instance as usize) else {
        return (ctx.background, false);
    };
    let Some(surface) = surface_at(inst, ray, &hit) else {
        return (ctx.background, false);
    };
    let mesh = inst.mesh;
    let point = SurfacePoint {
        origin: surface.origin,
        geometric: surface.geometric,
        shading: surface.shading,
        view: -Vec3::from(ray.direction).normalize_or_zero(),
    };
    let albedo = material::albedo(
        mesh,
        hit.triangle as usize,
        hit.uv.x,
        hit.uv.y,
        ctx.settings.flat_colour,
        &inst.material,
    );
    let brdf = Brdf::new(albedo, &inst.material);
    let ao = if ctx.settings.ambient_occlusion {
        ao::ambient_occlusion(
            ctx.accel,
            &point,
            ctx.settings.ao_rays,
            ctx.settings.ao_distance_mm,
            strata,
            sampler,
        )
    } else {
        1.0
    };
    lights::gather(
        &ctx.view.lights,
        &point,
        &brdf,
        ctx.settings.shadows,
        strata,
        sampler,
        samples,
        groups,
    );
    (albedo * ctx.view.ambient * ao, true)
}
