//! `pam-render bench`: where a frame's time goes, measured on this machine.
//!
//! BVH build (once per run), primary-ray throughput (the G-buffer alone), and end to end:
//! composition, shading at 1 sample per pixel with shadow rays, sensor, amodal and visible
//! masks, and the files written (JPEG/PNG, depth PNG, masks, JSON) into a temporary folder.

use std::time::Instant;

use scenes::Result;
use scenes::bop::{
    CameraEntry, DatasetCamera, FrameAnnotations, FrameImages, RgbFormat, SplitWriter,
    WriterOptions,
};
use scenes::preset::{ObjectSet, Preset, RgbFormat as PresetRgb};
use serde::Serialize;

use crate::compose::Composer;
use crate::frame::{FrameSettings, FrameTimings, PreparedScene, SceneGeometry};
use crate::gbuffer::GBuffer;
use crate::library::ModelLibrary;
use crate::models::load_run_models;
use crate::shade::ShadeSettings;

/// What to measure.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    pub preset: Preset,
    pub models_dir: Option<std::path::PathBuf>,
    /// Frames rendered and written for the end-to-end figure.
    pub frames: u32,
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
    pub bvh_build_ms: f64,
    pub primary_mrays_per_s: f64,
    pub frames_per_s: f64,
    pub compose_ms_per_scene: f64,
    /// Mean per frame, ms: G-buffer, shading, sensor, annotation, writing.
    pub gbuffer_ms: f64,
    pub shade_ms: f64,
    pub sensor_ms: f64,
    pub annotate_ms: f64,
    pub write_ms: f64,
    pub frames: u32,
}

impl BenchReport {
    pub fn table(&self) -> String {
        format!(
            "pam-render bench: preset {} ({} models), {}x{}, {} threads, {} frames\n\
             objects per scene        {:>9.1}\n\
             triangles per scene      {:>9.0}\n\
             BVH build (all models)   {:>9.1} ms\n\
             primary rays             {:>9.2} Mrays/s\n\
             end to end               {:>9.2} frames/s\n\
             compose                  {:>9.1} ms per scene\n\
             per frame: G-buffer {:.1}, shade {:.1}, sensor {:.1}, masks+gt_info {:.1}, write {:.1} ms\n",
            self.preset,
            self.models,
            self.width,
            self.height,
            self.threads,
            self.frames,
            self.objects_per_scene,
            self.triangles_per_scene,
            self.bvh_build_ms,
            self.primary_mrays_per_s,
            self.frames_per_s,
            self.compose_ms_per_scene,
            self.gbuffer_ms,
            self.shade_ms,
            self.sensor_ms,
            self.annotate_ms,
            self.write_ms
        )
    }
}

/// Runs the benchmark.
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
    preset.render.samples_per_pixel = 1;
    preset.render.shadows = true;
    preset.render.ambient_occlusion = false;
    let frames = cfg.frames.max(1);
    let views = preset.camera.views_per_scene.max(1);

    let models = load_run_models(&preset, cfg.models_dir.as_deref())?;
    let t = Instant::now();
    let library = ModelLibrary::build(models.targets.objects, models.distractors);
    let bvh_build_ms = t.elapsed().as_secs_f64() * 1e3;
    let composer = Composer::new(&library)?;
    let settings = FrameSettings {
        shade: ShadeSettings::from_preset(&preset.render),
        sensor: preset.sensor.clone(),
    };
    let tmp = std::env::temp_dir().join(format!("pam-render-bench-{}", std::process::id()));
    let k = preset.intrinsics();
    let options = WriterOptions {
        rgb: match preset.render.rgb_format {
            PresetRgb::Png => RgbFormat::Png,
            PresetRgb::Jpg => RgbFormat::Jpeg {
                quality: preset.render.jpeg_quality,
            },
        },
        ..Default::default()
    };
    let mut writer = SplitWriter::create(
        &tmp,
        "bench",
        DatasetCamera::from_intrinsics(&k, preset.camera.depth_scale),
        options,
    )?;

    let (mut compose_s, mut write_s, mut n_scenes) = (0.0, 0.0, 0u32);
    let (mut objects, mut triangles) = (0usize, 0usize);
    let mut stage = FrameTimings::default();
    let mut primary_mrays_per_s = 0.0;
    let start = Instant::now();
    let mut done = 0u32;
    while done < frames {
        let t = Instant::now();
        let layout = composer.compose(&preset, 0, n_scenes as u64)?;
        let geometry = SceneGeometry::new(&layout);
        let prepared = PreparedScene::new(&library, &layout, &geometry);
        compose_s += t.elapsed().as_secs_f64();
        objects += layout.objects.len();
        triangles += layout
            .objects
            .iter()
            .map(|o| library.models[o.model].blas.triangle_count())
            .sum::<usize>();
        if n_scenes == 0 {
            primary_mrays_per_s = primary_rays(&prepared, &layout.views[0].camera);
        }
        writer.begin_scene(n_scenes)?;
        for v in 0..views.min(frames - done) {
            let view = &layout.views[v as usize];
            let frame = prepared.render(view, &settings, 0, n_scenes as u64, v as u64)?;
            stage.gbuffer_s += frame.timings.gbuffer_s;
            stage.shade_s += frame.timings.shade_s;
            stage.sensor_s += frame.timings.sensor_s;
            stage.annotate_s += frame.timings.annotate_s;
            let t = Instant::now();
            let masks: Vec<_> = frame.annotations.iter().map(|a| a.mask.clone()).collect();
            let masks_visib: Vec<_> = frame
                .annotations
                .iter()
                .map(|a| a.mask_visib.clone())
                .collect();
            let mut camera = CameraEntry::new(&k, preset.camera.depth_scale);
            camera.cam_w2c = Some(view.camera.world_to_camera);
            writer.write_frame(
                n_scenes,
                v,
                &FrameImages {
                    rgb: &frame.rgb,
                    depth_mm: Some(&frame.depth_mm),
                    masks: &masks,
                    masks_visib: &masks_visib,
                },
                FrameAnnotations {
                    camera,
                    gt: frame.annotations.iter().map(|a| a.gt).collect(),
                    gt_info: frame.annotations.iter().map(|a| a.info).collect(),
                },
            )?;
            write_s += t.elapsed().as_secs_f64();
            done += 1;
        }
        writer.finish_scene(n_scenes)?;
        n_scenes += 1;
    }
    let total = start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&tmp);
    let per_frame = |s: f64| s * 1e3 / frames as f64;
    Ok(BenchReport {
        preset: preset.name.clone(),
        models: models_name,
        threads: rayon::current_num_threads(),
        width: k.width,
        height: k.height,
        objects_per_scene: objects as f64 / n_scenes as f64,
        triangles_per_scene: triangles as f64 / n_scenes as f64,
        bvh_build_ms,
        primary_mrays_per_s,
        frames_per_s: frames as f64 / total,
        compose_ms_per_scene: compose_s * 1e3 / n_scenes as f64,
        gbuffer_ms: per_frame(stage.gbuffer_s),
        shade_ms: per_frame(stage.shade_s),
        sensor_ms: per_frame(stage.sensor_s),
        annotate_ms: per_frame(stage.annotate_s),
        write_ms: per_frame(write_s),
        frames,
    })
}

/// Median primary-ray throughput (Mrays/s) over five G-buffer traces of one view.
fn primary_rays(prepared: &PreparedScene, camera: &crate::camera::Camera) -> f64 {
    let rays = (camera.intrinsics.width * camera.intrinsics.height) as f64;
    let mut times: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            let g = GBuffer::trace(&prepared.accel, camera);
            std::hint::black_box(&g);
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    rays / times[2] / 1e6
}
