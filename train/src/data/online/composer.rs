//! The composer threads ([`ComposerPool`]): scenes composed from a preset and a seed, each
//! with the bounding spheres of its targets ([`ComposedScene`]).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

use pam_render::compose::Composer;
use pam_render::frame::SceneGeometry;
use pam_render::library::ModelLibrary;
use pam_render::scene::SceneLayout;
use scenes::glam::DVec3;
use scenes::preset::Preset;

use crate::error::{Result, TrainError};

/// A composed scene and what its views need besides it.
pub(super) struct ComposedScene {
    pub(super) layout: SceneLayout,
    pub(super) geometry: SceneGeometry,
    /// The annotated objects, in layout order (the order of the rendered annotations).
    pub(super) targets: Vec<TargetSphere>,
}

/// A target and a sphere holding its mesh, for the out-of-view test of `instances`.
pub(super) struct TargetSphere {
    pub(super) obj_id: u32,
    pub(super) centre_mm: DVec3,
    pub(super) radius_mm: f64,
}

/// Threads that compose scenes, each with its own `Composer`: the composer borrows the
/// library, so it lives on a thread that owns a handle to it rather than in the source.
///
/// Their parallel parts (hulls, surface BVHs) run on a rayon pool of their own: on the global
/// pool they could wait for workers that are themselves blocked waiting for this scene.
pub(super) struct ComposerPool {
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
    pub(super) fn start(library: Arc<ModelLibrary>, n: usize) -> Result<ComposerPool> {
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

    pub(super) fn compose(
        &self,
        preset: Arc<Preset>,
        seed: u64,
        scene: u64,
    ) -> Result<ComposedScene> {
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
