//! Scene composition: which objects a scene holds, where they rest, the support surface and
//! walls around them, the camera views and their lights, all as a pure function of
//! (preset, model library, run seed, scene index).
//!
//! Every random choice is drawn from a [`rng::stream`] named by its purpose, so one part
//! (say, the textures) can change without moving the others, and a scene is the same bit for
//! bit on any thread count. Placement is `physics` (drop and settle with rapier, see
//! [`physics`]) or `stable` (rejection sampling of resting poses, see [`stable`]); both use
//! each model's convex hull, computed once per run in a [`Composer`].
//!
//! Frames: world +Z up, the support's top at z = 0, the placement area centred on the origin;
//! lengths in mm, angles in radians in code (degrees in presets).

pub mod environment;
pub mod hulls;
pub mod lights;
pub mod materials;
pub mod physics;
pub mod resting;
pub mod rng;
pub mod stable;
pub mod textures;
pub mod views;

use glam::{DMat3, DQuat, DVec3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use scenes::preset::{Placement, Preset, Range};
use scenes::{Error, Pose, Result};

use crate::library::ModelLibrary;
use crate::scene::{PlacedObject, SceneLayout};

pub use hulls::ModelHull;
pub use rng::stream;

/// Composes scenes over one library; holds the per-model hulls and stable poses so that
/// they are computed once per run, not per scene.
pub struct Composer<'a> {
    library: &'a ModelLibrary,
    hulls: Vec<ModelHull>,
}

impl<'a> Composer<'a> {
    /// Computes the hull of every model (in parallel; the result does not depend on the thread
    /// count). Fails on a model whose vertices span no volume.
    pub fn new(library: &'a ModelLibrary) -> Result<Composer<'a>> {
        Ok(Composer {
            hulls: hulls::library_hulls(library)?,
            library,
        })
    }

    pub fn library(&self) -> &ModelLibrary {
        self.library
    }

    /// The hull of each model, in library order.
    pub fn hulls(&self) -> &[ModelHull] {
        &self.hulls
    }

    /// Scene `scene_index` of the run seeded with `run_seed`.
    pub fn compose(&self, preset: &Preset, run_seed: u64, scene_index: u64) -> Result<SceneLayout> {
        preset.validate()?;
        let scene_rng = |purpose| rng::stream(run_seed, scene_index, rng::SCENE, purpose);
        let models = choose_models(preset, self.library, &mut scene_rng(rng::purpose::OBJECTS))?;
        let mut placement_rng = scene_rng(rng::purpose::PLACEMENT);
        let placed = match preset.scene.placement {
            Placement::Physics => {
                physics::drop_and_settle(&preset.scene, &self.hulls, &models, &mut placement_rng)
            }
            Placement::Stable => {
                stable::place_stable(&preset.scene, &self.hulls, &models, &mut placement_rng)
            }
        };
        let mut material_rng = scene_rng(rng::purpose::MATERIALS);
        let mut metallic_rng = scene_rng(rng::purpose::METALLIC);
        let objects: Vec<PlacedObject> = placed
            .into_iter()
            .map(|(model, pose)| {
                let drawn = materials::Material {
                    metallic: materials::metallic(&preset.materials, &mut metallic_rng),
                    ..materials::sample(&preset.materials, &mut material_rng)
                };
                let file = &self.library.models[model].object.mesh.surface;
                PlacedObject {
                    model,
                    pose,
                    annotated: self.library.models[model].is_target,
                    material: materials::with_file_surface(&preset.materials, drawn, file),
                }
            })
            .collect();
        let surfaces =
            environment::surfaces(&preset.scene, &mut scene_rng(rng::purpose::ENVIRONMENT));
        let views = (0..preset.camera.views_per_scene as u64)
            .map(|v| {
                let mut cam_rng = rng::stream(run_seed, scene_index, v, rng::purpose::CAMERA);
                let (camera, look_at) =
                    views::sample_view(preset, &self.hulls, &objects, &mut cam_rng);
                let mut light_rng = rng::stream(run_seed, scene_index, v, rng::purpose::LIGHTS);
                let mut view =
                    lights::sample_view_lighting(&preset.lighting, camera, look_at, &mut light_rng);
                if let Some(ceiling) = &preset.lighting.ceiling {
                    let mut r = rng::stream(run_seed, scene_index, v, rng::purpose::CEILING);
                    view.lights
                        .push(lights::ceiling_light(ceiling, &preset.lighting, &mut r));
                }
                view
            })
            .collect();
        Ok(SceneLayout {
            objects,
            surfaces,
            views,
        })
    }
}

/// Scene `scene_index` of the run seeded with `run_seed`: a one-off [`Composer`]. A run of
/// many scenes should build one [`Composer`] and call [`Composer::compose`], which does not
/// recompute the model hulls each time.
pub fn compose_scene(
    preset: &Preset,
    library: &ModelLibrary,
    run_seed: u64,
    scene_index: u64,
) -> Result<SceneLayout> {
    Composer::new(library)?.compose(preset, run_seed, scene_index)
}

/// The library indices of the scene's targets, then its distractors.
fn choose_models(
    preset: &Preset,
    library: &ModelLibrary,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<usize>> {
    let o = &preset.objects;
    let targets = library.targets();
    if targets.is_empty() {
        return Err(Error::Invalid(
            "the model library has no targets; a scene needs at least one".into(),
        ));
    }
    if !o.repeats && (o.targets_per_scene.min as usize) > targets.len() {
        return Err(Error::Invalid(format!(
            "objects.targets_per_scene asks for at least {} distinct targets (repeats = false) \
             but the library has {}",
            o.targets_per_scene.min,
            targets.len()
        )));
    }
    let mut k = uniform_count(rng, o.targets_per_scene);
    if !o.repeats {
        k = k.min(targets.len());
    }
    let mut chosen = pick(rng, &targets, k, o.repeats);
    // Distractors repeat only when the library has fewer than the scene asks for; a library
    // without distractors gives scenes without them.
    let distractors = library.distractors();
    let n = uniform_count(rng, o.distractors_per_scene);
    if !distractors.is_empty() {
        chosen.extend(pick(rng, &distractors, n, n > distractors.len()));
    }
    Ok(chosen)
}

/// `k` of `items`: with replacement, or a partial Fisher-Yates shuffle (`k <= len`).
fn pick(rng: &mut ChaCha8Rng, items: &[usize], k: usize, repeats: bool) -> Vec<usize> {
    if repeats {
        return (0..k)
            .map(|_| items[rng.random_range(0..items.len())])
            .collect();
    }
    let mut pool = items.to_vec();
    let k = k.min(pool.len());
    for i in 0..k {
        let j = rng.random_range(i..pool.len());
        pool.swap(i, j);
    }
    pool.truncate(k);
    pool
}

/// A count uniform in `[min, max]` (either order).
pub(crate) fn uniform_count(rng: &mut ChaCha8Rng, r: Range<u32>) -> usize {
    let (lo, hi) = (r.min.min(r.max), r.min.max(r.max));
    rng.random_range(lo..=hi) as usize
}

/// A value uniform in `[min, max]`; never panics (a reversed range is read the other way).
pub(crate) fn uniform(rng: &mut ChaCha8Rng, r: Range<f64>) -> f64 {
    r.min + (r.max - r.min) * rng.random::<f64>()
}

/// A rotation uniform over SO(3) (Shoemake's method).
pub(crate) fn random_rotation(rng: &mut ChaCha8Rng) -> DMat3 {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = DQuat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    );
    DMat3::from_quat(q.normalize())
}

/// The world position of a model's centre of mass.
pub(crate) fn world_com(pose: &Pose, hull: &ModelHull) -> DVec3 {
    pose.transform_point(hull.centre_of_mass)
}
