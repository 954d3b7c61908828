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

use std::collections::VecDeque;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use pam_render::camera::Camera;
use pam_render::compose::Composer;
use pam_render::frame::{FrameSettings, PreparedScene, SceneGeometry};
use pam_render::library::ModelLibrary;
use pam_render::models::{RunModels, load_run_models};
use pam_render::scene::SceneLayout;
use scenes::glam::DVec3;
use scenes::preset::Preset;
use scenes::{AnnotatedFrame, AnnotatedObject, Catalogue};

use super::source::{FrameSource, InstanceInfo};
use crate::error::{Result, TrainError};

/// How an [`OnlineRenderSource`] makes its frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineOptions {
    /// The render seed (pam-render's `--seed`): scenes and views derive from it.
    pub seed: u64,
    /// Frames of the virtual dataset (`len()`); scenes are `ceil(frames / views)`.
    pub frames: usize,
    /// Image size relative to the preset's (1.0: as the preset renders; 0.25: a quarter of
    /// each side, for CPU runs): the preset's camera scaled, as its `render.image_size_px`.
    pub scale: f64,
    /// Composed scenes kept (each holds its surfaces' meshes and textures).
    pub cached_scenes: usize,
    /// Rendered frames kept.
    pub cached_frames: usize,
    /// Threads composing scenes (at least 1).
    pub compose_threads: usize,
}

impl Default for OnlineOptions {
    fn default() -> Self {
        OnlineOptions {
            seed: 0,
            frames: 10_000,
            scale: 1.0,
            cached_scenes: 4,
            cached_frames: 8,
            compose_threads: 1,
        }
    }
}

/// What a source has made so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OnlineStats {
    pub scenes_composed: u64,
    pub frames_rendered: u64,
}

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

/// A composed scene and what its views need besides it.
struct ComposedScene {
    layout: SceneLayout,
    geometry: SceneGeometry,
    /// The annotated objects, in layout order (the order of the rendered annotations).
    targets: Vec<TargetSphere>,
}

/// A target and a sphere holding its mesh, for the out-of-view test of `instances`.
struct TargetSphere {
    obj_id: u32,
    centre_mm: DVec3,
    radius_mm: f64,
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

/// Whether any point of the ball (world, mm) can project onto a pixel centre of the image:
/// `false` when the ball lies wholly behind the camera or beyond one of the four planes
/// through the camera centre and the image's outer pixel edges.
pub fn may_be_seen(camera: &Camera, centre_mm: DVec3, radius_mm: f64) -> bool {
    let c = camera.world_to_camera.transform_point(centre_mm);
    let k = &camera.intrinsics;
    let (w, h) = (f64::from(k.width), f64::from(k.height));
    if c.z + radius_mm <= 0.0 {
        return false;
    }
    // A point in front of the camera projects to u >= -0.5 iff fx x + (cx + 0.5) z >= 0, and
    // so on for the other edges: the visible points lie on the inner side of every plane.
    let planes = [
        DVec3::new(k.fx, 0.0, k.cx + 0.5),
        DVec3::new(-k.fx, 0.0, w - 0.5 - k.cx),
        DVec3::new(0.0, k.fy, k.cy + 0.5),
        DVec3::new(0.0, -k.fy, h - 0.5 - k.cy),
    ];
    planes.iter().all(|n| n.dot(c) >= -radius_mm * n.length())
}

/// Threads that compose scenes, each with its own `Composer`: the composer borrows the
/// library, so it lives on a thread that owns a handle to it rather than in the source.
///
/// Their parallel parts (hulls, surface BVHs) run on a rayon pool of their own: on the global
/// pool they could wait for workers that are themselves blocked waiting for this scene.
struct ComposerPool {
    requests: Option<Sender<ComposeJob>>,
    threads: Vec<JoinHandle<()>>,
}

struct ComposeJob {
    preset: Arc<Preset>,
    seed: u64,
    scene: u64,
    reply: Sender<scenes::Result<ComposedScene>>,
}

impl ComposerPool {
    /// Starts `n` threads; fails when the models have no convex hull to place them by.
    fn start(library: Arc<ModelLibrary>, n: usize) -> Result<ComposerPool> {
        let (tx, rx) = channel::<ComposeJob>();
        let rx = Arc::new(Mutex::new(rx));
        let (ready_tx, ready_rx) = channel::<scenes::Result<()>>();
        let helpers = Arc::new(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .thread_name(|i| format!("pam-compose-helper-{i}"))
                .build()
                .map_err(|e| TrainError::Invalid(format!("online source: composer pool: {e}")))?,
        );
        let mut threads = Vec::with_capacity(n);
        for t in 0..n {
            let (library, rx, ready) = (Arc::clone(&library), Arc::clone(&rx), ready_tx.clone());
            let helpers = Arc::clone(&helpers);
            let handle = std::thread::Builder::new()
                .name(format!("pam-compose-{t}"))
                .spawn(move || compose_loop(&library, &helpers, &rx, ready))
                .map_err(|e| TrainError::Invalid(format!("online source: composer thread: {e}")))?;
            threads.push(handle);
        }
        drop(ready_tx);
        let pool = ComposerPool {
            requests: Some(tx),
            threads,
        };
        // One answer per thread (a thread that could not start has dropped its sender).
        for _ in 0..n {
            match ready_rx.recv() {
                Ok(started) => started?,
                Err(_) => {
                    return Err(TrainError::Invalid(
                        "online source: a composer thread stopped while starting".into(),
                    ));
                }
            }
        }
        Ok(pool)
    }

    fn compose(&self, preset: Arc<Preset>, seed: u64, scene: u64) -> Result<ComposedScene> {
        let stopped = || {
            TrainError::Invalid(format!(
                "online source: the composer threads stopped before composing scene {scene}"
            ))
        };
        let (reply, answer) = channel();
        let job = ComposeJob {
            preset,
            seed,
            scene,
            reply,
        };
        let requests = self.requests.as_ref().ok_or_else(stopped)?;
        requests.send(job).map_err(|_| stopped())?;
        Ok(answer.recv().map_err(|_| stopped())??)
    }
}

fn compose_loop(
    library: &ModelLibrary,
    helpers: &rayon::ThreadPool,
    jobs: &Mutex<Receiver<ComposeJob>>,
    ready: Sender<scenes::Result<()>>,
) {
    let composer = match helpers.install(|| Composer::new(library)) {
        Ok(c) => {
            // Dropped once sent, so that a thread dying while starting ends the wait too.
            let _ = ready.send(Ok(()));
            drop(ready);
            c
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    loop {
        let job = match jobs.lock().unwrap_or_else(PoisonError::into_inner).recv() {
            Ok(job) => job,
            // The pool was dropped.
            Err(_) => return,
        };
        let out = catch_unwind(AssertUnwindSafe(|| {
            helpers.install(|| compose_one(&composer, &job))
        }))
        .unwrap_or_else(|panic| {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(scenes::Error::Invalid(format!(
                "composing scene {} panicked: {what}",
                job.scene
            )))
        });
        // The requester is gone when its thread panicked: nothing to deliver to.
        let _ = job.reply.send(out);
    }
}

fn compose_one(composer: &Composer, job: &ComposeJob) -> scenes::Result<ComposedScene> {
    let layout = composer.compose(&job.preset, job.seed, job.scene)?;
    let library = composer.library();
    let hulls = composer.hulls();
    let targets = layout
        .objects
        .iter()
        .filter(|o| o.annotated)
        .map(|o| TargetSphere {
            obj_id: library.models[o.model].object.id,
            centre_mm: o.pose.transform_point(hulls[o.model].centre_of_mass),
            radius_mm: hulls[o.model].radius,
        })
        .collect();
    let geometry = SceneGeometry::new(&layout);
    Ok(ComposedScene {
        layout,
        geometry,
        targets,
    })
}

impl Drop for ComposerPool {
    fn drop(&mut self) {
        // Closing the channel ends every thread's loop.
        self.requests = None;
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// A bounded cache of the most recently used values by index.
///
/// Values are made outside the lock, and a value that another thread is making meanwhile is
/// made again rather than waited for: the loader's workers are rayon threads, and a worker
/// asking for a frame may be running, on its stack, a piece of another worker's render
/// (rayon steals work while a thread waits), so waiting for that render could wait for
/// itself. Both copies are equal: every value is a pure function of its index.
///
/// A few entries only: a linear scan of a deque is the recency list.
struct Recent<V> {
    capacity: usize,
    /// Most recently used first.
    slots: Mutex<VecDeque<(u64, Arc<V>)>>,
}

impl<V> Recent<V> {
    fn new(capacity: usize) -> Recent<V> {
        Recent {
            capacity,
            slots: Mutex::new(VecDeque::new()),
        }
    }

    fn lock(&self) -> MutexGuard<'_, VecDeque<(u64, Arc<V>)>> {
        self.slots.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The value of `key` if it is cached, made the most recently used.
    fn get(&self, key: u64) -> Option<Arc<V>> {
        let mut slots = self.lock();
        let p = slots.iter().position(|(k, _)| *k == key)?;
        let entry = slots.remove(p).expect("found above");
        let v = Arc::clone(&entry.1);
        slots.push_front(entry);
        Some(v)
    }

    /// The value of `key`: cached, or made here and cached.
    fn get_or_make(&self, key: u64, make: impl FnOnce() -> Result<V>) -> Result<Arc<V>> {
        if let Some(v) = self.get(key) {
            return Ok(v);
        }
        let v = Arc::new(make()?);
        let mut slots = self.lock();
        // Another thread may have cached its copy meanwhile: keep one.
        if let Some(p) = slots.iter().position(|(k, _)| *k == key) {
            slots.remove(p);
        }
        slots.push_front((key, Arc::clone(&v)));
        slots.truncate(self.capacity);
        Ok(v)
    }
}
