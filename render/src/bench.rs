//! `pam-render bench`: where a frame's time goes, measured on this machine.
//!
//! BVH build (once per run), primary-ray throughput (the G-buffer alone), and end to end:
//! composition, shading (the direct shader at 1 sample per pixel with shadow rays unless
//! `--spp` says otherwise, or the path tracer), sensor, amodal and visible masks, and the
//! files written (JPEG/PNG, depth PNG, masks, JSON) into a temporary folder. With the path
//! tracer it also times the path tracing of one view alone: paths and rays (closest-hit and
//! shadow) per second.

use std::time::Instant;

use scenes::Result;
use scenes::preset::{Integrator, ObjectSet, Preset};
use serde::Serialize;

use crate::frame::{PreparedScene, with_scene};
use crate::gbuffer::GBuffer;
use crate::job::{JobConfig, StageTimes, run_job};
use crate::pbr::light_set::LightSet;
use crate::pbr::path::{PathSettings, render_view_counted};

/// What to measure.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    pub preset: Preset,
    pub models_dir: Option<std::path::PathBuf>,
    /// Frames rendered and written for the end-to-end figure.
    pub frames: u32,
    /// The integrator; `None` keeps the preset's.
    pub integrator: Option<Integrator>,
    /// Samples per pixel; `None` is 1 for the direct shader and the preset's for the path
    /// tracer.
    pub samples_per_pixel: Option<u32>,
    /// Path depth; `None` keeps the preset's.
    pub max_depth: Option<u32>,
}

/// The measurements (`--json` prints this object).
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub preset: String,
    /// "builtin" when the built-in objects stood in for the preset's set.
    pub models: String,
    pub threads: usize,
    pub width: u32,
    pub height: u32,
    pub objects_per_scene: f64,
    pub triangles_per_scene: f64,
    pub primary_mrays_per_s: f64,
    pub frames_per_s: f64,
    /// "direct" or "path".
    pub integrator: String,
    pub samples_per_pixel: u32,
    pub max_depth: u32,
    /// Path tracing of one view alone (the path tracer only): seconds, camera paths per second
    /// and million rays per second, closest-hit and shadow rays together.
    pub path_view_s: Option<f64>,
    pub paths_per_s: Option<f64>,
    pub mrays_per_s: Option<f64>,
    /// BVH build, composition per scene, and per-frame stages (ms), as the job measured them.
    #[serde(flatten)]
    pub stages: StageTimes,
    pub frames: u32,
}

impl BenchReport {
    pub fn table(&self) -> String {
        let depth = if self.integrator == "path" {
            format!(", depth {}", self.max_depth)
        } else {
            String::new()
        };
        let mut out = format!(
            "pam-render bench: preset {} ({} models), {}x{}, {} threads, {} frames, {} at {} spp{depth}\n",
            self.preset,
            self.models,
            self.width,
            self.height,
            self.threads,
            self.frames,
            self.integrator,
            self.samples_per_pixel,
        );
        if let (Some(t), Some(p), Some(r)) = (self.path_view_s, self.paths_per_s, self.mrays_per_s)
        {
            out += &format!(
                "path tracing one view    {:>9.3} s ({:.2} Mpaths/s, {:.2} Mrays/s, all rays)\n",
                t,
                p / 1e6,
                r
            );
        }
        out + &format!(
            "objects per scene        {:>9.1}\n\
             triangles per scene      {:>9.0}\n\
             BVH build (all models)   {:>9.1} ms\n\
             primary rays             {:>9.2} Mrays/s\n\
             end to end               {:>9.2} frames/s\n\
             compose                  {:>9.1} ms per scene\n\
             per frame: G-buffer {:.1}, shade {:.1}, sensor {:.1}, masks+gt_info {:.1}, write {:.1} ms (on its own thread)\n",
            self.objects_per_scene,
            self.triangles_per_scene,
            self.stages.bvh_build_ms,
            self.primary_mrays_per_s,
            self.frames_per_s,
            self.stages.compose_ms_per_scene,
            self.stages.gbuffer_ms,
            self.stages.shade_ms,
            self.stages.sensor_ms,
            self.stages.annotate_ms,
            self.stages.write_ms
        )
    }
}

/// Runs the benchmark: a dataset job into a temporary folder for the end-to-end figures, and
/// [`PRIMARY_TRACES`] G-buffer traces of one view for the primary-ray throughput.
pub fn run_bench(cfg: &BenchConfig) -> Result<BenchReport> {
    let mut preset = cfg.preset.clone();
    let mut models_name = cfg
        .models_dir
        .as_ref()
        .map_or("builtin".to_string(), |d| d.display().to_string());
    if cfg.models_dir.is_none() && preset.objects.set != ObjectSet::Builtin {
        preset.objects.set = ObjectSet::Builtin;
        preset.objects.select.clear();
        models_name = "builtin (standing in for the preset's set)".into();
    }
    if let Some(i) = cfg.integrator {
        preset.render.integrator = i;
    }
    if let Some(d) = cfg.max_depth {
        preset.render.max_depth = d;
    }
    let path = preset.render.integrator == Integrator::Path;
    preset.render.samples_per_pixel = match (cfg.samples_per_pixel, path) {
        (Some(n), _) => n,
        (None, true) => preset.render.samples_per_pixel,
        (None, false) => 1,
    };
    preset.render.shadows = true;
    preset.render.ambient_occlusion = false;
    preset.validate()?;
    let frames = cfg.frames.max(1);
    let views = preset.camera.views_per_scene.max(1).min(frames);
    preset.camera.views_per_scene = views;

    // Primary rays (and path tracing) on the first view of the first scene.
    let (primary_mrays_per_s, objects_per_scene, triangles_per_scene, traced) = with_scene(
        &preset,
        cfg.models_dir.as_deref(),
        0,
        0,
        |library, layout, prepared| {
            let triangles: usize = layout
                .objects
                .iter()
                .map(|o| library.models[o.model].blas.triangle_count())
                .sum();
            let traced = if path {
                Some(path_trace(
                    prepared,
                    &layout.views[0],
                    &PathSettings::from_preset(&preset.render),
                )?)
            } else {
                None
            };
            Ok((
                primary_rays(prepared, &layout.views[0].camera),
                layout.objects.len() as f64,
                triangles as f64,
                traced,
            ))
        },
    )?;

    let tmp = tempfile_dir()?;
    let job = JobConfig {
        preset: preset.clone(),
        models_dir: cfg.models_dir.clone(),
        points_dir: None,
        out: tmp.clone(),
        split: "bench".into(),
        scenes: frames.div_ceil(views),
        seed: 0,
        shard: (0, 1),
        resume: false,
        progress: false,
    };
    let summary = run_job(&job);
    let _ = std::fs::remove_dir_all(&tmp);
    let summary = summary?;
    let k = preset.intrinsics();
    Ok(BenchReport {
        preset: preset.name.clone(),
        models: models_name,
        threads: rayon::current_num_threads(),
        width: k.width,
        height: k.height,
        objects_per_scene,
        triangles_per_scene,
        primary_mrays_per_s,
        frames_per_s: summary.frames_per_second(),
        integrator: if path { "path" } else { "direct" }.into(),
        samples_per_pixel: preset.render.samples_per_pixel,
        max_depth: preset.render.max_depth,
        path_view_s: traced.map(|t| t.seconds),
        paths_per_s: traced.map(|t| t.paths as f64 / t.seconds),
        mrays_per_s: traced.map(|t| t.rays as f64 / t.seconds / 1e6),
        stages: summary.stages.clone(),
        frames: summary.frames_rendered as u32,
    })
}

/// One view's path tracing: the median time of [`PATH_TRACES`] renders and what one traced.
#[derive(Debug, Clone, Copy)]
struct Traced {
    seconds: f64,
    paths: u64,
    rays: u64,
}

/// Renders of the path-tracing figure (each is a whole view at the preset's samples).
const PATH_TRACES: usize = 3;

fn path_trace(
    prepared: &PreparedScene,
    view: &crate::scene::View,
    settings: &PathSettings,
) -> Result<Traced> {
    let lights = LightSet::from_view(&view.lights, view.ambient);
    let world = prepared.world()?;
    let mut runs = Vec::with_capacity(PATH_TRACES);
    for _ in 0..PATH_TRACES {
        let t = Instant::now();
        let (image, stats) = render_view_counted(
            &prepared.accel,
            world,
            &prepared.instances,
            view,
            &lights,
            settings,
            0,
        )?;
        std::hint::black_box(&image);
        runs.push((t.elapsed().as_secs_f64(), stats));
    }
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (seconds, stats) = runs[PATH_TRACES / 2];
    Ok(Traced {
        seconds,
        paths: stats.paths,
        rays: stats.rays,
    })
}

/// A fresh folder under the system's temporary directory.
fn tempfile_dir() -> Result<std::path::PathBuf> {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let dir = std::env::temp_dir().join(format!("pam-render-bench-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| scenes::Error::io(&dir, e))?;
    Ok(dir)
}

/// Traces of the primary-ray figure. With five, the median moved by up to 30 % between runs on
/// a shared 2-core VM; fifteen take about 0.3 s with the YCB meshes.
const PRIMARY_TRACES: usize = 15;

/// Median primary-ray throughput (Mrays/s) over [`PRIMARY_TRACES`] G-buffer traces of one view.
fn primary_rays(prepared: &PreparedScene, camera: &crate::camera::Camera) -> f64 {
    let rays = (camera.intrinsics.width * camera.intrinsics.height) as f64;
    let mut times: Vec<f64> = (0..PRIMARY_TRACES)
        .map(|_| {
            let t = Instant::now();
            let g = GBuffer::trace(&prepared.accel, camera);
            std::hint::black_box(&g);
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    rays / times[PRIMARY_TRACES / 2] / 1e6
}
