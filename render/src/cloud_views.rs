//! `pam-render clouds`: a point-cloud classification set made from rendered depth, one class
//! per object, as a partial-view counterpart of ModelNet40.
//!
//! Each view shows one object alone (no support, no clutter) in a uniformly random rotation
//! about its bounding-box centre, seen from a camera on a sphere around that centre (uniform
//! direction, random roll) at the distance where the object's bounding sphere fills
//! [`CloudViewsConfig::fill`] of the image's shorter side. The object's pixels of the exact
//! z-depth (no sensor noise) are back-projected to camera-frame points in mm, with the
//! camera-facing normals of the triangles hit; N of them are drawn (padded by cyclic
//! repetition when fewer are visible; views with fewer than `min_pixels` are skipped) and
//! shuffled (so the first n of them are a uniform subsample, as in PointNet++'s files), then
//! moved to the unit sphere (centroid at 0, max norm 1), keeping the camera's axes (x right,
//! y down, z forward). Two options make the set closer to ModelNet40, whose shapes are aligned
//! and whose sizes differ: [`ViewFrame::Object`] writes the points in the object's own frame
//! (the view decides only which side is seen), and [`ViewScale::FixedMm`] divides by a fixed
//! length instead of the cloud's own radius, so a can stays smaller than a cracker box.
//! Views `0..n_train` of every object are the train split, the rest test.
//! The set is written in the `modelnet40_normal_resampled` layout
//! ([`scenes::clouds::writer`]), items named `<object>_<view + 1, 4 digits>`.
//!
//! Every random choice is a stream of (run seed, BOP object id, view, purpose)
//! ([`crate::compose::rng`]), so a view's cloud is the same whether the object is rendered
//! alone or with others, and the files are the same for any thread count.

use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use scenes::catalogue::{Catalogue, CatalogueOptions, ObjectRef};
use scenes::clouds::writer::WrittenItem;
use scenes::clouds::{Normalisation, PointCloud, ResampledWriter, Split};
use scenes::{Error, Intrinsics, LoadOptions, ObjectModel, Pose, Quaternion, Result};
use serde::Serialize;

use crate::accel::{Instance, SceneAccel};
use crate::camera::{Camera, pose_to_affine};
use crate::compose::rng;
use crate::compose::views::look_at_pose;
use crate::gbuffer::GBuffer;
use crate::library::{LibraryModel, ModelLibrary};

/// Stream purposes (in the range [`rng::purpose::USER`] leaves to tools outside composition).
pub mod purpose {
    /// The object's rotation.
    pub const OBJECT_ROTATION: u64 = 110;
    /// The camera's direction and roll.
    pub const CAMERA: u64 = 111;
    /// Which visible pixels become the cloud's points.
    pub const POINTS: u64 = 112;
    /// The order they are written in.
    pub const ORDER: u64 = 113;
}

/// The axes a view's cloud is written in (`--frame camera|object`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ViewFrame {
    /// The camera's (x right, y down, z forward): every view is in a random orientation.
    #[default]
    Camera,
    /// The object model's own axes, as ModelNet40's aligned shapes: views differ only in the
    /// side that is seen.
    Object,
}

/// How a view's cloud is scaled once its centroid is at the origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ViewScale {
    /// Divided by its largest norm (PointNet++'s `pc_normalize`): sizes are lost.
    #[default]
    UnitSphere,
    /// Divided by a fixed length in mm: sizes are kept.
    FixedMm(f64),
}

/// What to render.
#[derive(Debug, Clone)]
pub struct CloudViewsConfig {
    /// A BOP or YCB-Video models folder; `None` renders the built-in objects.
    pub models_dir: Option<PathBuf>,
    /// Render only these objects (by BOP id or name); `None` renders all.
    pub objects: Option<Vec<ObjectRef>>,
    /// Root of the set to write.
    pub out: PathBuf,
    /// Views per object.
    pub views: u32,
    /// Points per cloud.
    pub points: usize,
    pub seed: u64,
    /// Views with fewer visible object pixels are skipped.
    pub min_pixels: usize,
    /// Share of each object's views (the first ones) in the train split; at least one view
    /// goes to each split when there are two or more.
    pub train_fraction: f64,
    /// The camera; the default is the LineMod Kinect at half resolution (320x240).
    pub intrinsics: Intrinsics,
    /// Share of the image's shorter side the object's bounding sphere spans (0..1).
    pub fill: f64,
    pub frame: ViewFrame,
    pub scale: ViewScale,
    pub progress: bool,
}

impl Default for CloudViewsConfig {
    fn default() -> Self {
        CloudViewsConfig {
            models_dir: None,
            objects: None,
            out: PathBuf::from("clouds"),
            views: 100,
            points: 1024,
            seed: 0,
            min_pixels: 100,
            train_fraction: 0.8,
            intrinsics: Intrinsics::LINEMOD.scaled(0.5),
            fill: 0.8,
            frame: ViewFrame::Camera,
            scale: ViewScale::UnitSphere,
            progress: false,
        }
    }
}

impl CloudViewsConfig {
    /// How many of an object's views are train views (the rest are test).
    pub fn train_views(&self) -> u32 {
        let n = (self.train_fraction * self.views as f64).round() as u32;
        if self.views >= 2 {
            n.clamp(1, self.views - 1)
        } else {
            self.views
        }
    }

    /// The split of view `view`.
    pub fn split_of(&self, view: u32) -> Split {
        if view < self.train_views() {
            Split::Train
        } else {
            Split::Test
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::Invalid(what));
        if self.views == 0 || self.points == 0 {
            return bad(format!(
                "--views {} --points {}: expected at least 1 of each",
                self.views, self.points
            ));
        }
        if !(self.fill > 0.0 && self.fill < 1.0) {
            return bad(format!("fill {}: expected a share in (0, 1)", self.fill));
        }
        if let ViewScale::FixedMm(mm) = self.scale
            && !(mm > 0.0 && mm.is_finite())
        {
            return bad(format!("--scale-mm {mm}: expected a positive length in mm"));
        }
        if !(0.0..=1.0).contains(&self.train_fraction) {
            return bad(format!(
                "train fraction {}: expected a share in [0, 1]",
                self.train_fraction
            ));
        }
        Ok(())
    }
}

/// One rendered view of one object.
#[derive(Debug, Clone)]
pub struct ViewCloud {
    /// Model-to-camera pose (mm) the object was rendered in.
    pub object_to_camera: Pose,
    pub camera: Camera,
    /// Pixels where the object's surface was hit.
    pub visible_pixels: usize,
    /// The cloud as written and the map back to mm in [`CloudViewsConfig::frame`]'s axes;
    /// `None` when fewer than `min_pixels` pixels were visible.
    pub canonical: Option<(PointCloud, Normalisation)>,
}

/// What a run did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CloudViewsSummary {
    pub objects: usize,
    pub views_rendered: u64,
    pub train_items: u64,
    pub test_items: u64,
    /// Views with fewer than `min_pixels` visible pixels (not written).
    pub views_skipped: u64,
    /// Written views with fewer visible pixels than points (padded by repetition).
    pub views_padded: u64,
    pub min_visible_pixels: u64,
    pub mean_visible_pixels: f64,
    pub max_visible_pixels: u64,
    pub seconds: f64,
}

impl CloudViewsSummary {
    /// A few human-readable lines.
    pub fn report(&self) -> String {
        format!(
            "{} views of {} objects in {:.1} s: {} train and {} test clouds written, {} views \
             skipped (too few pixels), {} padded\nvisible pixels per view: min {}, mean {:.0}, \
             max {}\n",
            self.views_rendered,
            self.objects,
            self.seconds,
            self.train_items,
            self.test_items,
            self.views_skipped,
            self.views_padded,
            self.min_visible_pixels,
            self.mean_visible_pixels,
            self.max_visible_pixels
        )
    }
}

/// The objects to render: the models folder or the built-in set, narrowed to `objects`.
pub fn load_objects(cfg: &CloudViewsConfig) -> Result<Vec<ObjectModel>> {
    let catalogue = match &cfg.models_dir {
        Some(dir) => Catalogue::load(
            dir,
            &CatalogueOptions {
                objects: cfg.objects.clone(),
                mesh: LoadOptions {
                    skip_textures: true,
                    ..Default::default()
                },
                dataset: None,
            },
        )?,
        None => Catalogue::builtin(),
    };
    let Some(wanted) = &cfg.objects else {
        return Ok(catalogue.objects);
    };
    let mut chosen = Vec::new();
    for r in wanted {
        let found = catalogue.iter().find(|m| match r {
            ObjectRef::Id(id) => m.id == *id,
            ObjectRef::Name(name) => &m.name == name,
        });
        let Some(model) = found else {
            let what = match r {
                ObjectRef::Id(id) => format!("id {id}"),
                ObjectRef::Name(name) => format!("{name:?}"),
            };
            return Err(Error::Invalid(format!(
                "object {what} is not in the catalogue; it has {}",
                catalogue.names().join(", ")
            )));
        };
        if !chosen.iter().any(|m: &ObjectModel| m.id == model.id) {
            chosen.push(model.clone());
        }
    }
    Ok(chosen)
}

/// The rotation and camera of view `view` of `model`: the object turned uniformly at random
/// about its bounding-box centre, which sits at the world origin; the camera on a sphere
/// around it, looking at it, rolled at random. Returns (model-to-world pose, camera).
pub fn view_setup(model: &ObjectModel, cfg: &CloudViewsConfig, view: u32) -> (Pose, Camera) {
    let stream = |p| rng::stream(cfg.seed, model.id as u64, view as u64, p);
    let r = uniform_rotation(&mut stream(purpose::OBJECT_ROTATION));
    let aabb = model.mesh.aabb();
    let centre = aabb.center().as_dvec3();
    let radius = model
        .mesh
        .positions
        .iter()
        .map(|p| (p.as_dvec3() - centre).length())
        .fold(0.0f64, f64::max)
        .max(1e-3);
    let object = Pose::new(r.to_matrix(), -(r.to_matrix() * centre));
    let k = &cfg.intrinsics;
    // The bounding sphere seen head-on projects to a circle of radius f tan(asin(r / d)).
    let half_px = cfg.fill * k.width.min(k.height) as f64 / 2.0;
    let half_angle = (half_px / k.fx.max(k.fy)).atan();
    let distance = radius / half_angle.sin();
    let mut cam_rng = stream(purpose::CAMERA);
    let dir = unit_vector(&mut cam_rng);
    let roll = cam_rng.random::<f64>() * std::f64::consts::TAU;
    let camera = Camera::new(*k, look_at_pose(dir * distance, DVec3::ZERO, roll));
    (object, camera)
}

/// Renders view `view` of `model` and makes its cloud; see the module documentation.
pub fn render_view(model: &LibraryModel, cfg: &CloudViewsConfig, view: u32) -> ViewCloud {
    let (object, camera) = view_setup(&model.object, cfg, view);
    let accel = SceneAccel::build(
        vec![&model.blas],
        vec![Instance {
            blas: 0,
            model_to_world: pose_to_affine(&object),
        }],
    );
    let g = GBuffer::trace(&accel, &camera);
    let object_to_camera = camera.world_to_camera.compose(&object);
    let rot = object_to_camera.r;
    let to_model = object_to_camera.inverse();
    let mesh = &model.object.mesh;
    let k = &camera.intrinsics;
    let mut points = Vec::new();
    let mut normals = Vec::new();
    for v in 0..g.height {
        for u in 0..g.width {
            let i = g.index(u, v);
            let (Some(hit), true) = (g.hits[i], g.instance[i] == 0) else {
                continue;
            };
            let p = k.back_project(u as f64, v as f64, hit.t as f64);
            let [a, b, c] = mesh.triangles[hit.triangle as usize]
                .map(|j| mesh.positions[j as usize].as_dvec3());
            let mut n = (rot * (b - a).cross(c - a)).normalize_or_zero();
            // Seen from the camera: a triangle hit from behind (an open or inside-out mesh)
            // gets the normal of the side that was seen.
            if n.dot(p) > 0.0 {
                n = -n;
            }
            let (p, n) = match cfg.frame {
                ViewFrame::Camera => (p, n),
                ViewFrame::Object => (to_model.transform_point(p), to_model.transform_vector(n)),
            };
            points.push(p.as_vec3());
            normals.push(n.as_vec3());
        }
    }
    let visible_pixels = points.len();
    let canonical = (visible_pixels >= cfg.min_pixels.max(1)).then(|| {
        let seed = rng::hash(&[
            cfg.seed,
            model.object.id as u64,
            view as u64,
            purpose::POINTS,
        ]);
        let all = PointCloud {
            points,
            normals: Some(normals),
        };
        // Shuffled, so that a reader taking the first N points (PointNet++'s does) gets a
        // uniform subsample rather than the top rows of the image.
        let mut cloud = all
            .resample(cfg.points, seed)
            .expect("a non-empty cloud resamples")
            .shuffled(rng::hash(&[seed, purpose::ORDER]));
        let to_frame = match cfg.scale {
            ViewScale::UnitSphere => cloud.normalize_unit_sphere(),
            ViewScale::FixedMm(mm) => cloud.normalize_fixed_scale(mm),
        };
        (cloud, to_frame)
    });
    ViewCloud {
        object_to_camera,
        camera,
        visible_pixels,
        canonical,
    }
}

/// Renders every view of every object and writes the set; see the module documentation.
pub fn render_cloud_views(cfg: &CloudViewsConfig) -> Result<CloudViewsSummary> {
    cfg.validate()?;
    let start = Instant::now();
    let mut objects = load_objects(cfg)?;
    // Class ids follow the names' order, as ModelNet's do.
    objects.sort_by(|a, b| a.name.cmp(&b.name));
    let class_names: Vec<String> = objects.iter().map(|m| m.name.clone()).collect();
    let writer = ResampledWriter::new(&cfg.out, class_names)?;
    let library = ModelLibrary::build(objects, Vec::new());
    let tasks: Vec<(usize, u32)> = (0..library.models.len())
        .flat_map(|c| (0..cfg.views).map(move |v| (c, v)))
        .collect();
    let bar = progress_bar(cfg.progress, tasks.len() as u64);
    let outcomes: Vec<Result<(Option<WrittenItem>, usize)>> = tasks
        .par_iter()
        .map(|&(class_id, view)| {
            let rendered = render_view(&library.models[class_id], cfg, view);
            let written = match &rendered.canonical {
                Some((cloud, _)) => {
                    let name = writer.item_name(class_id, view as u64 + 1);
                    Some(writer.write_item(class_id, cfg.split_of(view), &name, cloud)?)
                }
                None => None,
            };
            bar.inc(1);
            Ok((written, rendered.visible_pixels))
        })
        .collect();
    bar.finish_and_clear();
    // The first failure in task order, so the error does not depend on thread timing.
    let outcomes = outcomes.into_iter().collect::<Result<Vec<_>>>()?;
    let mut summary = CloudViewsSummary {
        objects: library.models.len(),
        min_visible_pixels: u64::MAX,
        ..Default::default()
    };
    let mut items = Vec::new();
    let mut pixel_sum = 0u64;
    for (written, pixels) in outcomes {
        let pixels = pixels as u64;
        summary.views_rendered += 1;
        summary.min_visible_pixels = summary.min_visible_pixels.min(pixels);
        summary.max_visible_pixels = summary.max_visible_pixels.max(pixels);
        pixel_sum += pixels;
        let Some(item) = written else {
            summary.views_skipped += 1;
            continue;
        };
        match item.split {
            Split::Train => summary.train_items += 1,
            Split::Test => summary.test_items += 1,
        }
        if pixels < cfg.points as u64 {
            summary.views_padded += 1;
        }
        items.push(item);
    }
    writer.finish(&items)?;
    if summary.views_rendered > 0 {
        summary.mean_visible_pixels = pixel_sum as f64 / summary.views_rendered as f64;
    } else {
        summary.min_visible_pixels = 0;
    }
    summary.seconds = start.elapsed().as_secs_f64();
    Ok(summary)
}

/// A rotation uniform over SO(3) (Shoemake 1992: a uniform unit quaternion from three
/// uniform numbers).
fn uniform_rotation(rng: &mut ChaCha8Rng) -> Quaternion {
    let (u1, u2, u3) = (
        rng.random::<f64>(),
        rng.random::<f64>(),
        rng.random::<f64>(),
    );
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    )
}

/// A direction uniform on the unit sphere (uniform height, uniform azimuth).
fn unit_vector(rng: &mut ChaCha8Rng) -> DVec3 {
    let z = 2.0 * rng.random::<f64>() - 1.0;
    let phi = std::f64::consts::TAU * rng.random::<f64>();
    let r = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

fn progress_bar(show: bool, len: u64) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} views, {per_sec}, ETA {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar
}

#[cfg(test)]
mod tests;
