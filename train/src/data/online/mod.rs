//! Frames rendered on the fly by pam-render instead of read from files: an
//! [`OnlineRenderSource`] is a virtual dataset of `frames` frames whose frame `i` is view
//! `i % views` of scene `i / views` of a scene preset, composed and rendered from a seed.
//!
//! Frame `i` is what `pam-render --preset P --seed S` writes as image `i % views` of scene
//! `i / views` (the same pure function of preset, models, seed, scene and view), before the
//! files' encoding: depth stays unquantised float millimetres. So the same `i` gives the same
//! bytes on any thread count, in any order, in any process, and a dataset rendered to disk
//! with the same settings holds the same frames.
//!
//! Costs, and what is cached: composing a scene (placement, views, lights) is needed by all
//! its views, and rendering a view by every instance the loader samples from it, so both are
//! kept in small most-recently-used caches. Two threads asking for the same uncached frame at
//! once both render it (see [`Recent`] for why neither waits). Scenes are composed on the
//! source's own composer threads, each holding pam-render's `Composer` (the models' convex
//! hulls, computed once per thread). [`FrameSource::instances`] only composes: it lists the
//! scene's targets in the order the rendered frame annotates them, and marks those whose
//! bounding sphere lies outside the view (no visible pixel); once a frame is rendered its
//! exact pixel counts are given, as BOP's `scene_gt_info.json` gives them. Building a
//! loader's item index therefore composes every scene once (`frames / views` compositions,
//! one thread), and renders nothing.
//!
//! A loader that shuffles reaches a frame's instances at unrelated times, so it renders a
//! frame about once per sampled instance; one that reads in order renders each frame once.
//!
//! - [`OnlineRenderSource`] (here): the virtual dataset and its frames.
//! - `options`: [`OnlineOptions`] and [`OnlineStats`].
//! - `composer`: the composer threads and the composed scenes.
//! - `recent`: the caches (`Recent`).
//! - `visibility`: the out-of-view test ([`may_be_seen`]).

mod composer;
mod options;
mod recent;
mod visibility;

pub use options::{OnlineOptions, OnlineStats};
pub use visibility::may_be_seen;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use pam_render::frame::{FrameSettings, PreparedScene};
use pam_render::library::ModelLibrary;
use pam_render::models::{RunModels, load_run_models};
use scenes::preset::Preset;
use scenes::{AnnotatedFrame, AnnotatedObject, Catalogue};

use self::composer::{ComposedScene, ComposerPool};
use self::recent::Recent;
use super::source::{FrameSource, InstanceInfo};
use crate::error::{Result, TrainError};

/// A virtual dataset rendered on demand; see the module documentation.
pub struct OnlineRenderSource {
    name: String,
    preset: Arc<Preset>,
    settings: FrameSettings,
    library: Arc<ModelLibrary>,
    catalogue: Arc<Catalogue>,
    composers: Arc<ComposerPool>,
    options: OnlineOptions,
    views: u32,
    scenes: Recent<ComposedScene>,
    frames: Recent<RenderedFrame>,
    composed: AtomicU64,
    rendered: AtomicU64,
}

struct RenderedFrame {
    frame: AnnotatedFrame,
    instances: Vec<InstanceInfo>,
}

impl OnlineRenderSource {
    /// Loads the preset's models (`models_dir` for the `ycbv`, `lm` and `folder` object sets,
    /// none for `builtin`) and starts the composer threads.
    pub fn new(
        preset: &Preset,
        models_dir: Option<&Path>,
        options: OnlineOptions,
    ) -> Result<OnlineRenderSource> {
        let models = load_run_models(preset, models_dir)?;
        OnlineRenderSource::from_run_models(preset, models, options)
    }

    /// A source over models already loaded with `pam_render::models::load_run_models` (the
    /// caller may have needed their catalogue first).
    pub fn from_run_models(
        preset: &Preset,
        models: RunModels,
        options: OnlineOptions,
    ) -> Result<OnlineRenderSource> {
        if !(options.scale.is_finite() && options.scale > 0.0) {
            return Err(TrainError::Invalid(format!(
                "online source: scale: expected a positive factor, found {}",
                options.scale
            )));
        }
        let mut preset = preset.clone();
        if options.scale != 1.0 {
            let k = preset.intrinsics();
            let size = |px: u32| (f64::from(px) * options.scale).round().max(1.0) as u32;
            preset.render.image_size_px = Some([size(k.width), size(k.height)]);
        }
        preset.validate()?;
        let catalogue = Arc::new(models.targets.clone());
        let library = Arc::new(ModelLibrary::build(
            models.targets.objects,
            models.distractors,
        ));
        let composers = Arc::new(ComposerPool::start(
            Arc::clone(&library),
            options.compose_threads.max(1),
        )?);
        Ok(OnlineRenderSource::assemble(
            Arc::new(preset),
            library,
            catalogue,
            composers,
            options,
        ))
    }

    fn assemble(
        preset: Arc<Preset>,
        library: Arc<ModelLibrary>,
        catalogue: Arc<Catalogue>,
        composers: Arc<ComposerPool>,
        options: OnlineOptions,
    ) -> OnlineRenderSource {
        let k = preset.intrinsics();
        OnlineRenderSource {
            name: format!(
                "online:{} (seed {}, {} frames, {}x{})",
                preset.name, options.seed, options.frames, k.width, k.height
            ),
            settings: FrameSettings::from_preset(&preset),
            views: preset.camera.views_per_scene,
            preset,
            library,
            catalogue,
            composers,
            scenes: Recent::new(options.cached_scenes),
            frames: Recent::new(options.cached_frames),
            options,
            composed: AtomicU64::new(0),
            rendered: AtomicU64::new(0),
        }
    }

    /// Another virtual dataset of the same preset and models (a validation set: another
    /// seed), sharing the models and composer threads, with its own caches.
    pub fn reseeded(&self, seed: u64, frames: usize) -> OnlineRenderSource {
        OnlineRenderSource::assemble(
            Arc::clone(&self.preset),
            Arc::clone(&self.library),
            Arc::clone(&self.catalogue),
            Arc::clone(&self.composers),
            OnlineOptions {
                seed,
                frames,
                ..self.options
            },
        )
    }

    /// The target models (BOP ids, names, meshes in mm): the catalogue to train on.
    pub fn catalogue(&self) -> &Catalogue {
        &self.catalogue
    }

    /// The preset as rendered (with the scaled image size).
    pub fn preset(&self) -> &Preset {
        &self.preset
    }

    pub fn options(&self) -> &OnlineOptions {
        &self.options
    }

    /// Views per scene.
    pub fn views(&self) -> u32 {
        self.views
    }

    /// The (scene, view) of frame `i`.
    pub fn scene_view(&self, i: usize) -> (u64, u32) {
        let v = self.views as usize;
        ((i / v) as u64, (i % v) as u32)
    }

    /// Scenes composed and frames rendered so far (cache hits not counted).
    pub fn stats(&self) -> OnlineStats {
        OnlineStats {
            scenes_composed: self.composed.load(Ordering::Relaxed),
            frames_rendered: self.rendered.load(Ordering::Relaxed),
        }
    }

    fn check(&self, i: usize) -> Result<()> {
        if i < self.options.frames {
            return Ok(());
        }
        Err(TrainError::Invalid(format!(
            "{}: frame {i} asked for, but the source has {} frames",
            self.name, self.options.frames
        )))
    }

    fn scene(&self, scene: u64) -> Result<Arc<ComposedScene>> {
        self.scenes.get_or_make(scene, || {
            let composed =
                self.composers
                    .compose(Arc::clone(&self.preset), self.options.seed, scene)?;
            self.composed.fetch_add(1, Ordering::Relaxed);
            Ok(composed)
        })
    }

    fn rendered(&self, i: usize) -> Result<Arc<RenderedFrame>> {
        self.check(i)?;
        self.frames.get_or_make(i as u64, || {
            let (scene_index, view_index) = self.scene_view(i);
            let scene = self.scene(scene_index)?;
            let view = &scene.layout.views[view_index as usize];
            let prepared = PreparedScene::new(
                &self.library,
                &scene.layout,
                &scene.geometry,
                self.preset.render.integrator,
            );
            let frame = prepared.render(
                view,
                &self.settings,
                self.options.seed,
                scene_index,
                u64::from(view_index),
            )?;
            self.rendered.fetch_add(1, Ordering::Relaxed);
            let instances = frame
                .annotations
                .iter()
                .map(|a| InstanceInfo {
                    obj_id: a.gt.obj_id,
                    max_valid_depth_px: Some(a.info.px_count_valid.min(a.info.px_count_visib)),
                })
                .collect();
            let objects = frame
                .annotations
                .into_iter()
                .map(|a| AnnotatedObject {
                    obj_id: a.gt.obj_id,
                    pose: a.gt.pose,
                    mask_visib: a.mask_visib,
                    bbox_xywh: Some(a.info.bbox_visib),
                })
                .collect();
            let frame = AnnotatedFrame {
                source: format!("{} scene {scene_index} view {view_index}", self.name),
                rgb: frame.rgb,
                depth_mm: frame.depth_mm,
                intrinsics: view.camera.intrinsics,
                objects,
            };
            frame.validate()?;
            Ok(RenderedFrame { frame, instances })
        })
    }
}

impl FrameSource for OnlineRenderSource {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.options.frames
    }

    fn frame(&self, i: usize) -> Result<AnnotatedFrame> {
        Ok(self.rendered(i)?.frame.clone())
    }

    /// The rendered frame's exact counts when it is cached; otherwise the composed scene's
    /// targets, with a bound of 0 pixels for those that cannot be seen. Never renders.
    fn instances(&self, i: usize) -> Result<Vec<InstanceInfo>> {
        self.check(i)?;
        if let Some(f) = self.frames.get(i as u64) {
            return Ok(f.instances.clone());
        }
        let (scene_index, view_index) = self.scene_view(i);
        let scene = self.scene(scene_index)?;
        let camera = &scene.layout.views[view_index as usize].camera;
        Ok(scene
            .targets
            .iter()
            .map(|t| InstanceInfo {
                obj_id: t.obj_id,
                max_valid_depth_px: (!may_be_seen(camera, t.centre_mm, t.radius_mm)).then_some(0),
            })
            .collect())
    }
}
