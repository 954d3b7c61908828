//! `pam-render export-mitsuba`: one frame as a Mitsuba 3 scene, for checking the path tracer
//! against a reference renderer.
//!
//! Written to the output folder:
//! - `scene.xml`: a `path` integrator with the preset's `max_depth` and Russian roulette from
//!   segment 5 (as pam's), a `perspective` sensor with the view's pose, horizontal field of
//!   view from `fx` and the principal point as Mitsuba's offsets, an `hdrfilm` with a box
//!   filter, every instance as a `ply` shape with a two-sided BSDF, the lights as `point`
//!   emitters and `rectangle` or `disk` shapes with `area` emitters (black behind), and the
//!   ambient term as a `constant` emitter. Lengths are millimetres, as pam's world.
//! - `meshes/NNN.ply`: each instance in world coordinates (objects first, then the room).
//! - `textures/NNN.png`: base-colour textures, read with nearest-texel lookups as pam does.
//! - `frame.json`: what each instance is (object id and name, or a room surface).
//! - with a render sample count: `pam.exr`, pam's own linear radiance of the frame (the
//!   `rgb_linear` EXR of a dataset run where `fx = fy`), `instance.png` (16 bits a pixel: the
//!   instance index plus one, 0 where the centre ray hits nothing) and the render's wall time
//!   in `frame.json`.
//!
//! What does not map exactly (see `docs/render.md`): Mitsuba's `principled` BSDF is Disney's
//! (retro-reflective diffuse, exact dielectric Fresnel) where pam's is glTF's (Lambert, Schlick),
//! so only materials with `specular = 0` and `metallic = 0`, written as `diffuse`, are the same
//! surface in both; vertex colours are interpolated in linear RGB by Mitsuba and in sRGB bytes
//! by pam; Mitsuba has square pixels, so the frame is exported and rendered by pam with `fy`
//! equal to `fx`; a tint other than 1 is baked into an 8-bit texture.

mod ply;
mod xml;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;
use scenes::preset::Preset;
use scenes::{Error, Result};

use crate::accel::WorldBvh;
use crate::frame::{PreparedScene, with_scene};
use crate::gbuffer::GBuffer;
use crate::pbr::light_set::LightSet;
use crate::pbr::path::{PathSettings, render_view_counted};
use crate::scene::{SceneLayout, View};
use crate::shade::tonemap::{linear_to_srgb8, srgb8_to_linear3};
use ply::{PlyVertexData, write_ply};
pub use xml::{InstanceXml, SurfaceColour};

/// Which frame to export, and where.
#[derive(Debug, Clone)]
pub struct ExportConfig {
    pub preset: Preset,
    pub models_dir: Option<PathBuf>,
    pub seed: u64,
    pub scene: u64,
    pub view: u32,
    pub out: PathBuf,
    /// Mitsuba's sample count in `scene.xml`.
    pub mitsuba_spp: u32,
    /// Also render the frame with pam at this many samples per pixel (`pam.exr`).
    pub render_spp: Option<u32>,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct ExportSummary {
    pub instances: usize,
    pub emitters: usize,
    /// Seconds pam's render took (with `render_spp`).
    pub render_s: Option<f64>,
}

/// Writes the frame (see the module docs).
pub fn export_mitsuba(cfg: &ExportConfig) -> Result<ExportSummary> {
    cfg.preset.validate()?;
    if cfg.mitsuba_spp == 0 || cfg.render_spp == Some(0) {
        return Err(Error::Invalid(format!(
            "export-mitsuba: --spp {} --render-spp {:?}; expected at least 1 sample per pixel",
            cfg.mitsuba_spp, cfg.render_spp
        )));
    }
    for sub in ["meshes", "textures"] {
        let d = cfg.out.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
    }
    with_scene(
        &cfg.preset,
        cfg.models_dir.as_deref(),
        cfg.seed,
        cfg.scene,
        |library, layout, prepared| {
            let view = layout.views.get(cfg.view as usize).ok_or_else(|| {
                Error::Invalid(format!(
                    "--view {}: the preset has {} views per scene; expected 0 to {}",
                    cfg.view,
                    layout.views.len(),
                    layout.views.len().saturating_sub(1)
                ))
            })?;
            let view = &square_pixels(view);
            let instances = write_instances(&cfg.out, prepared)?;
            let lights = LightSet::from_view(&view.lights, view.ambient);
            let text = xml::scene_xml(&cfg.preset, view, &lights, &instances, cfg.mitsuba_spp);
            scenes::io::write_atomic(&cfg.out.join("scene.xml"), text.as_bytes())?;
            let render_s = match cfg.render_spp {
                Some(spp) => Some(render_reference_frame(cfg, prepared, view, &lights, spp)?),
                None => None,
            };
            let names = instance_names(library, layout);
            let json = serde_json::json!({
                "preset": cfg.preset.name,
                "seed": cfg.seed,
                "scene": cfg.scene,
                "view": cfg.view,
                "max_depth": cfg.preset.render.max_depth,
                "mitsuba_spp": cfg.mitsuba_spp,
                "render_spp": cfg.render_spp,
                "render_s": render_s,
                "threads": rayon::current_num_threads(),
                "camera": camera_json(view),
                "instances": names,
            });
            let text = serde_json::to_string_pretty(&json).expect("plain JSON");
            scenes::io::write_atomic(&cfg.out.join("frame.json"), text.as_bytes())?;
            Ok(ExportSummary {
                instances: instances.len(),
                emitters: lights.emitters().len() + usize::from(lights.environment().is_some()),
                render_s,
            })
        },
    )
}

/// `view` with `fy` set to `fx`: Mitsuba's pixels are square, so the exported camera and pam's
/// render of it both use this one, and their silhouettes agree to the sub-pixel.
fn square_pixels(view: &View) -> View {
    let mut k = view.camera.intrinsics;
    k.fy = k.fx;
    View {
        camera: crate::camera::Camera::new(k, view.camera.world_to_camera),
        ..view.clone()
    }
}

/// Sets every material of `preset` Lambertian: objects' and the room's specular level and
/// the objects' metallic to 0 (the other draws keep their values).
pub fn make_lambertian(preset: &mut Preset) {
    let zero = scenes::preset::Range::new(0.0, 0.0);
    preset.materials.specular = zero;
    preset.materials.metallic = zero;
    preset.scene.surface_specular = Some(zero);
}

/// The camera as `frame.json` records it: OpenCV intrinsics and the camera-to-world matrix
/// (row-major, mm).
fn camera_json(view: &View) -> serde_json::Value {
    let k = &view.camera.intrinsics;
    let m = glam::Mat4::from(view.camera.camera_to_world());
    serde_json::json!({
        "width": k.width, "height": k.height,
        "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
        "camera_to_world": m.transpose().to_cols_array_2d(),
    })
}

/// Per instance: `{"index", "kind", "obj_id", "name"}`.
fn instance_names(
    library: &crate::library::ModelLibrary,
    layout: &SceneLayout,
) -> Vec<serde_json::Value> {
    let mut out: Vec<serde_json::Value> = layout
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let m = &library.models[o.model].object;
            serde_json::json!({
                "index": i,
                "kind": if o.annotated { "target" } else { "distractor" },
                "obj_id": m.id,
                "name": m.name,
            })
        })
        .collect();
    let n = out.len();
    out.extend((0..layout.surfaces.len()).map(|j| {
        serde_json::json!({ "index": n + j, "kind": "surface", "obj_id": null, "name": "room" })
    }));
    out
}

/// Writes every instance's mesh and texture and returns how `scene.xml` refers to them.
fn write_instances(out: &Path, prepared: &PreparedScene) -> Result<Vec<InstanceXml>> {
    let mut textures: HashMap<(usize, [u32; 3]), String> = HashMap::new();
    let mut written = Vec::new();
    for (i, inst) in prepared.instances.iter().enumerate() {
        let mesh = inst.mesh;
        let tint = inst.material.tint;
        let textured = mesh.texture.as_ref().zip(mesh.uvs.as_ref());
        let colours: Option<Vec<Vec3>> = match (textured, &mesh.colors) {
            (None, Some(c)) => Some(
                c.iter()
                    .map(|&b| (srgb8_to_linear3(b) * tint).clamp(Vec3::ZERO, Vec3::ONE))
                    .collect(),
            ),
            _ => None,
        };
        let colour = match (textured, &colours) {
            (Some((tex, _)), _) => {
                let key = (Arc::as_ptr(tex) as usize, tint.to_array().map(f32::to_bits));
                let name = match textures.get(&key) {
                    Some(n) => n.clone(),
                    None => {
                        let name = format!("textures/{:03}.png", textures.len());
                        write_texture(&out.join(&name), &tex.image, tint)?;
                        textures.insert(key, name.clone());
                        name
                    }
                };
                SurfaceColour::Texture(name)
            }
            (None, Some(_)) => SurfaceColour::VertexColour,
            (None, None) => SurfaceColour::Constant(
                (srgb8_to_linear3(PathSettings::default().flat_colour) * tint)
                    .clamp(Vec3::ZERO, Vec3::ONE),
            ),
        };
        let ply = format!("meshes/{i:03}.ply");
        let data = PlyVertexData {
            normals: true,
            uvs: textured.map(|(_, uv)| uv.as_slice()),
            colours: colours.as_deref(),
        };
        write_ply(&out.join(&ply), mesh, &inst.model_to_world, &data)?;
        written.push(InstanceXml {
            ply,
            colour,
            material: inst.material,
        });
    }
    Ok(written)
}

/// Writes `image` times `tint` as an 8-bit sRGB PNG (the image itself when the tint is 1).
fn write_texture(path: &Path, image: &image::RgbImage, tint: Vec3) -> Result<()> {
    let mut img = image.clone();
    if tint != Vec3::ONE {
        for p in img.pixels_mut() {
            let c = (srgb8_to_linear3(p.0) * tint).clamp(Vec3::ZERO, Vec3::ONE);
            p.0 = c.to_array().map(linear_to_srgb8);
        }
    }
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::format(path, "PNG encoding", e.to_string()))?;
    scenes::io::write_atomic(path, &bytes)
}

/// Renders the frame with pam's path tracer into `pam.exr` (the seed a dataset run gives this
/// frame, so it equals that run's `rgb_linear` at the same samples) and the instance image
/// into `instance.png`; returns the render's wall time.
fn render_reference_frame(
    cfg: &ExportConfig,
    prepared: &PreparedScene,
    view: &View,
    lights: &LightSet,
    spp: u32,
) -> Result<f64> {
    let settings = PathSettings {
        samples_per_pixel: spp,
        ..PathSettings::from_preset(&cfg.preset.render)
    };
    let built;
    let world = match &prepared.world {
        Some(world) => world,
        None => {
            built = WorldBvh::build(&prepared.accel);
            &built
        }
    };
    let t = Instant::now();
    let (linear, _) = render_view_counted(
        &prepared.accel,
        world,
        &prepared.instances,
        view,
        lights,
        &settings,
        crate::compose::rng::hash(&[
            cfg.seed,
            cfg.scene,
            u64::from(cfg.view),
            crate::frame::purpose::SHADE,
        ]),
    )?;
    let seconds = t.elapsed().as_secs_f64();
    let k = &view.camera.intrinsics;
    let data = linear.iter().flat_map(|c| c.to_array()).collect();
    let img = image::Rgb32FImage::from_raw(k.width, k.height, data).expect("one per pixel");
    scenes::bop::write_rgb_linear_exr(&cfg.out.join("pam.exr"), &img)?;
    let g = GBuffer::trace(&prepared.accel, &view.camera);
    let ids =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(k.width, k.height, |u, v| {
            let id = g.instance[g.index(u, v)];
            image::Luma([if id == crate::gbuffer::NO_INSTANCE {
                0
            } else {
                (id + 1).min(u32::from(u16::MAX)) as u16
            }])
        });
    let mut bytes = Vec::new();
    ids.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::format(cfg.out.join("instance.png"), "PNG encoding", e.to_string()))?;
    scenes::io::write_atomic(&cfg.out.join("instance.png"), &bytes)?;
    Ok(seconds)
}
