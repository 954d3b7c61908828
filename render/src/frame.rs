//! One frame, end to end: G-buffer, shading (direct or path traced), sensor effects, ground
//! truth.
//!
//! Per view randomness (pixel samples, sensor noise) comes from streams keyed by (run seed,
//! scene, view, purpose), so a frame is the same whether it is rendered in a full run, a
//! shard or a resumed run, on any number of threads.

use std::time::Instant;

use glam::Vec3;
use image::{ImageBuffer, RgbImage};
use scenes::Result;
use scenes::bop::DepthMm;
use scenes::preset::{Integrator, Sensor};

use crate::accel::{Blas, Instance, SceneAccel, WorldBvh};
use crate::annotate::{ObjectAnnotation, Target, VisibilityRule, annotate_view};
use crate::camera::pose_to_affine;
use crate::compose::rng;
use crate::gbuffer::GBuffer;
use crate::library::ModelLibrary;
use crate::pbr::light_set::LightSet;
use crate::pbr::path::{PathSettings, render_view};
use crate::scene::{SceneLayout, ShadingInstance, View};
use crate::sensor::{noisy_depth, noisy_rgb};
use crate::shade::{ShadeSettings, shade_view, to_srgb8};

/// Stream purposes of the frame pipeline (composition uses values below 100).
pub mod purpose {
    pub const SHADE: u64 = 100;
    pub const DEPTH_NOISE: u64 = 101;
    pub const RGB_NOISE: u64 = 102;
}

/// How frames are made.
#[derive(Debug, Clone)]
pub struct FrameSettings {
    /// The direct shader's settings (`integrator = "direct"`).
    pub shade: ShadeSettings,
    /// The path tracer's settings; `None` renders with the direct shader.
    pub path: Option<PathSettings>,
    /// Keep the linear radiance ([`Frame::rgb_linear`]).
    pub keep_linear: bool,
    pub sensor: Sensor,
    pub visibility: VisibilityRule,
}

impl FrameSettings {
    /// The settings a preset's `[render]` and `[sensor]` tables ask for.
    pub fn from_preset(preset: &scenes::preset::Preset) -> FrameSettings {
        FrameSettings {
            shade: ShadeSettings::from_preset(&preset.render),
            path: (preset.render.integrator == scenes::preset::Integrator::Path)
                .then(|| PathSettings::from_preset(&preset.render)),
            keep_linear: preset.render.rgb_linear_exr,
            sensor: preset.sensor.clone(),
            visibility: VisibilityRule::from_preset(&preset.render, preset.camera.depth_scale),
        }
    }
}

/// A rendered frame.
pub struct Frame {
    pub rgb: RgbImage,
    /// The radiance the sRGB image was made from, before sensor noise (when
    /// [`FrameSettings::keep_linear`] asks for it).
    pub rgb_linear: Option<image::Rgb32FImage>,
    /// Sensor depth in mm (0 = missing).
    pub depth_mm: DepthMm,
    /// One per annotated object, in the scene's object order.
    pub annotations: Vec<ObjectAnnotation>,
    /// Where the time went.
    pub timings: FrameTimings,
}

/// Wall-clock seconds per stage of one frame.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct FrameTimings {
    pub gbuffer_s: f64,
    pub shade_s: f64,
    pub sensor_s: f64,
    pub annotate_s: f64,
}

/// The per-scene part of the geometry: BVHs of the support surface and walls.
pub struct SceneGeometry {
    surface_blases: Vec<Blas>,
}

impl SceneGeometry {
    pub fn new(layout: &SceneLayout) -> SceneGeometry {
        SceneGeometry {
            surface_blases: layout
                .surfaces
                .iter()
                .map(|s| Blas::build(&s.mesh))
                .collect(),
        }
    }
}

/// A scene ready to trace: the accelerator and what the shader needs per instance (objects
/// first, in layout order, then the surfaces).
pub struct PreparedScene<'a> {
    pub accel: SceneAccel<'a>,
    /// The one-level tree the path tracer's secondary rays use; built for that integrator
    /// only.
    pub world: Option<WorldBvh>,
    pub instances: Vec<ShadingInstance<'a>>,
    pub targets: Vec<Target>,
}

impl<'a> PreparedScene<'a> {
    /// The scene's accelerators for rendering with `integrator`.
    pub fn new(
        library: &'a ModelLibrary,
        layout: &'a SceneLayout,
        geometry: &'a SceneGeometry,
        integrator: Integrator,
    ) -> Self {
        let mut blases: Vec<&Blas> = library.models.iter().map(|m| &m.blas).collect();
        let n_models = blases.len();
        blases.extend(geometry.surface_blases.iter());
        let mut instances = Vec::new();
        let mut shading = Vec::new();
        let mut targets = Vec::new();
        for (i, o) in layout.objects.iter().enumerate() {
            let m2w = pose_to_affine(&o.pose);
            instances.push(Instance {
                blas: o.model,
                model_to_world: m2w,
            });
            shading.push(ShadingInstance {
                mesh: &library.models[o.model].object.mesh,
                model_to_world: m2w,
                material: o.material,
            });
            if o.annotated {
                targets.push(Target {
                    instance: i,
                    obj_id: library.models[o.model].object.id,
                    model_to_world: o.pose,
                });
            }
        }
        for (j, s) in layout.surfaces.iter().enumerate() {
            instances.push(Instance {
                blas: n_models + j,
                model_to_world: glam::Affine3A::IDENTITY,
            });
            shading.push(ShadingInstance {
                mesh: &s.mesh,
                model_to_world: glam::Affine3A::IDENTITY,
                material: s.material,
            });
        }
        let accel = SceneAccel::build(blases, instances);
        let world = (integrator == Integrator::Path).then(|| WorldBvh::build(&accel));
        PreparedScene {
            accel,
            world,
            instances: shading,
            targets,
        }
    }

    /// The tree the path tracer's secondary rays use; an error for a scene prepared for the
    /// direct integrator.
    pub fn world(&self) -> Result<&WorldBvh> {
        self.world.as_ref().ok_or_else(|| {
            scenes::Error::Invalid("path tracing a scene prepared for the direct integrator".into())
        })
    }

    /// Renders view `view_index` of scene `scene_index`.
    pub fn render(
        &self,
        view: &View,
        settings: &FrameSettings,
        run_seed: u64,
        scene_index: u64,
        view_index: u64,
    ) -> Result<Frame> {
        let seed = |p| rng::hash(&[run_seed, scene_index, view_index, p]);
        let camera = &view.camera;
        let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
        let mut timings = FrameTimings::default();
        let mut clock = Instant::now();
        let mut lap = || {
            let t = clock.elapsed().as_secs_f64();
            clock = Instant::now();
            t
        };
        let g = GBuffer::trace(&self.accel, camera);
        timings.gbuffer_s = lap();
        let linear = match &settings.path {
            None => shade_view(
                &self.accel,
                &self.instances,
                view,
                &g,
                &settings.shade,
                seed(purpose::SHADE),
            )?,
            Some(path) => render_view(
                &self.accel,
                self.world()?,
                &self.instances,
                view,
                &LightSet::from_view(&view.lights, view.ambient),
                path,
                seed(purpose::SHADE),
            )?,
        };
        timings.shade_s = lap();
        let rgb_linear = settings.keep_linear.then(|| {
            let data = linear.iter().flat_map(|c| c.to_array()).collect();
            image::Rgb32FImage::from_raw(w, h, data).expect("one radiance per pixel")
        });
        let linear: Vec<Vec3> = noisy_rgb(
            &linear,
            w,
            h,
            &settings.sensor.rgb,
            seed(purpose::RGB_NOISE),
        )?;
        let rgb = to_srgb8(&linear, w, h);
        let depth = noisy_depth(
            &g,
            &self.instances,
            camera,
            &settings.sensor.depth,
            seed(purpose::DEPTH_NOISE),
        )?;
        let depth_mm: DepthMm = ImageBuffer::from_raw(w, h, depth)
            .ok_or_else(|| scenes::Error::Invalid("sensor depth has the wrong size".into()))?;
        timings.sensor_s = lap();
        let annotations = annotate_view(
            &self.accel,
            camera,
            &g,
            &depth_mm,
            &self.targets,
            settings.visibility,
        )?;
        timings.annotate_s = lap();
        Ok(Frame {
            rgb,
            rgb_linear,
            depth_mm,
            annotations,
            timings,
        })
    }
}

/// Loads the preset's models, composes scene `scene_index` and hands the prepared scene to
/// `f`: what a single-scene tool (preview, bench) needs without running a dataset job.
pub fn with_scene<R>(
    preset: &scenes::preset::Preset,
    models_dir: Option<&std::path::Path>,
    run_seed: u64,
    scene_index: u64,
    f: impl FnOnce(&ModelLibrary, &SceneLayout, &PreparedScene) -> Result<R>,
) -> Result<R> {
    let models = crate::models::load_run_models(preset, models_dir)?;
    let library = ModelLibrary::build(models.targets.objects, models.distractors);
    let composer = crate::compose::Composer::new(&library)?;
    let layout = composer.compose(preset, run_seed, scene_index)?;
    let geometry = SceneGeometry::new(&layout);
    let prepared = PreparedScene::new(&library, &layout, &geometry, preset.render.integrator);
    f(&library, &layout, &prepared)
}
