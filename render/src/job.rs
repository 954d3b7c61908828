//! The dataset job: scenes of a shard, rendered and written as a BOP split, resumable.
//!
//! Shard `i` of `n` renders scenes `i, i + n, i + 2n, ...`; every scene and frame is a pure
//! function of (preset, models, seed, scene index, view index), so the files are the same for
//! any `--threads` and any sharding. Resuming skips the frames that are complete on disk (see
//! `scenes::bop::writer`) and renders the rest, which gives the same bytes as an uninterrupted
//! run; a complete frame is never rewritten.

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use scenes::bop::{
    CameraEntry, DatasetCamera, FrameAnnotations, FrameImages, RgbFormat, SplitWriter,
    WriterOptions,
};
use scenes::preset::{Preset, RgbFormat as PresetRgb};
use scenes::{Error, Result};
use serde::{Deserialize, Serialize};

use crate::compose::Composer;
use crate::frame::{FrameSettings, PreparedScene, SceneGeometry};
use crate::library::ModelLibrary;
use crate::models::load_run_models;
use crate::shade::ShadeSettings;

/// What to render.
#[derive(Debug, Clone)]
pub struct JobConfig {
    pub preset: Preset,
    /// The `--models` folder, when the preset's object set needs one.
    pub models_dir: Option<PathBuf>,
    /// Dataset root: `camera.json`, `models/` and the split folder go here.
    pub out: PathBuf,
    /// Split folder name (BOP's synthetic splits are `train_pbr`).
    pub split: String,
    /// Number of scenes in the whole dataset (all shards together).
    pub scenes: u32,
    pub seed: u64,
    /// `(i, n)`: this process renders scenes `i, i + n, ...`.
    pub shard: (u32, u32),
    /// Continue a killed run instead of refusing a folder with frames in it.
    pub resume: bool,
    /// Show a progress bar.
    pub progress: bool,
}

/// What a job did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct JobSummary {
    pub frames_rendered: u64,
    pub frames_skipped: u64,
    pub scenes: u64,
    pub annotations: u64,
    pub seconds: f64,
    /// Annotated objects by visib_fract, in tenths (`[0, 0.1)`, ..., `[0.9, 1.0]`).
    pub visib_fract_histogram: [u64; 10],
}

impl JobSummary {
    pub fn frames_per_second(&self) -> f64 {
        if self.seconds > 0.0 {
            self.frames_rendered as f64 / self.seconds
        } else {
            0.0
        }
    }

    /// A few human-readable lines.
    pub fn report(&self) -> String {
        let mut s = format!(
            "{} frames rendered ({} already on disk) in {} scenes, {:.1} s, {:.2} frames/s; {} annotated objects\n\
             visib_fract histogram:\n",
            self.frames_rendered,
            self.frames_skipped,
            self.scenes,
            self.seconds,
            self.frames_per_second(),
            self.annotations
        );
        let max = self
            .visib_fract_histogram
            .iter()
            .copied()
            .max()
            .unwrap_or(0)
            .max(1);
        for (i, &n) in self.visib_fract_histogram.iter().enumerate() {
            let bar = "#".repeat(((n * 40) / max) as usize);
            s += &format!(
                "  {:.1}-{:.1} {n:>7} {bar}\n",
                i as f64 / 10.0,
                (i + 1) as f64 / 10.0
            );
        }
        s
    }
}

/// Identifies a dataset's content: a resumed or sharded run must match it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Manifest {
    generator: String,
    preset_toml: String,
    seed: u64,
    scenes: u32,
    split: String,
    objects: Vec<(u32, String)>,
}

const MANIFEST: &str = "pam_render.json";

/// Runs the job. Returns the summary; errors name the file or setting at fault, and leave
/// every complete frame intact.
pub fn run_job(cfg: &JobConfig) -> Result<JobSummary> {
    let (shard_i, shard_n) = cfg.shard;
    if shard_n == 0 || shard_i >= shard_n {
        return Err(Error::Invalid(format!(
            "--shard {shard_i}/{shard_n}: expected I/N with 0 <= I < N"
        )));
    }
    let start = Instant::now();
    let preset = &cfg.preset;
    preset.validate()?;
    let run_models = load_run_models(preset, cfg.models_dir.as_deref())?;
    let objects: Vec<(u32, String)> = run_models
        .targets
        .iter()
        .map(|m| (m.id, m.name.clone()))
        .collect();
    check_manifest(cfg, objects)?;

    // The dataset is self-contained: its models folder is written once (models_info.json
    // last, so its presence means the folder is complete).
    let models_dir = cfg.out.join("models");
    if !models_dir.join("models_info.json").exists() {
        run_models.targets.save_bop_models(&models_dir)?;
    }

    let intrinsics = preset.intrinsics();
    let depth_scale = preset.camera.depth_scale;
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
        &cfg.out,
        &cfg.split,
        DatasetCamera::from_intrinsics(&intrinsics, depth_scale),
        options,
    )?;

    let library = ModelLibrary::build(run_models.targets.objects, run_models.distractors);
    let composer = Composer::new(&library)?;
    let settings = FrameSettings {
        shade: ShadeSettings::from_preset(&preset.render),
        sensor: preset.sensor.clone(),
    };
    let views = preset.camera.views_per_scene;
    let my_scenes: Vec<u32> = (shard_i..cfg.scenes).step_by(shard_n as usize).collect();
    let bar = progress_bar(cfg.progress, my_scenes.len() as u64 * views as u64);
    let mut summary = JobSummary::default();

    for &scene in &my_scenes {
        let done = writer.begin_scene(scene)?;
        if !done.is_empty() && !cfg.resume {
            return Err(Error::Invalid(format!(
                "{}: scene {scene} already has {} frames; pass --resume to finish the dataset, \
                 or choose another --out",
                writer.split_dir().display(),
                done.len()
            )));
        }
        summary.scenes += 1;
        let todo: Vec<u32> = (0..views).filter(|v| !done.contains(v)).collect();
        summary.frames_skipped += (views as usize - todo.len()) as u64;
        bar.inc((views as usize - todo.len()) as u64);
        if todo.is_empty() {
            continue;
        }
        let layout = composer.compose(preset, cfg.seed, scene as u64)?;
        let geometry = SceneGeometry::new(&layout);
        let prepared = PreparedScene::new(&library, &layout, &geometry);
        for v in todo {
            let view = &layout.views[v as usize];
            let frame = prepared.render(view, &settings, cfg.seed, scene as u64, v as u64)?;
            let masks: Vec<_> = frame.annotations.iter().map(|a| a.mask.clone()).collect();
            let masks_visib: Vec<_> = frame
                .annotations
                .iter()
                .map(|a| a.mask_visib.clone())
                .collect();
            for a in &frame.annotations {
                let bin = ((a.info.visib_fract * 10.0) as usize).min(9);
                summary.visib_fract_histogram[bin] += 1;
            }
            summary.annotations += frame.annotations.len() as u64;
            let images = FrameImages {
                rgb: &frame.rgb,
                depth_mm: Some(&frame.depth_mm),
                masks: &masks,
                masks_visib: &masks_visib,
            };
            let mut camera = CameraEntry::new(&intrinsics, depth_scale);
            camera.cam_w2c = Some(view.camera.world_to_camera);
            let annotations = FrameAnnotations {
                camera,
                gt: frame.annotations.iter().map(|a| a.gt).collect(),
                gt_info: frame.annotations.iter().map(|a| a.info).collect(),
            };
            writer.write_frame(scene, v, &images, annotations)?;
            summary.frames_rendered += 1;
            bar.inc(1);
        }
        writer.finish_scene(scene)?;
    }
    writer.finish()?;
    bar.finish_and_clear();
    summary.seconds = start.elapsed().as_secs_f64();
    Ok(summary)
}

/// Writes the manifest of a new dataset, or checks that an existing one describes this run.
fn check_manifest(cfg: &JobConfig, objects: Vec<(u32, String)>) -> Result<()> {
    let manifest = Manifest {
        generator: format!("pam-render {}", env!("CARGO_PKG_VERSION")),
        preset_toml: cfg.preset.to_toml_string()?,
        seed: cfg.seed,
        scenes: cfg.scenes,
        split: cfg.split.clone(),
        objects,
    };
    let path = cfg.out.join(MANIFEST);
    if path.exists() {
        let existing: Manifest = scenes::io::read_json(&path)?;
        if existing != manifest {
            return Err(Error::format(
                &path,
                "document",
                "this folder holds a dataset made with other settings (preset, seed, scene \
                 count, split or objects differ); choose another --out",
            ));
        }
        return Ok(());
    }
    let text =
        serde_json::to_string_pretty(&manifest).map_err(|e| Error::Invalid(e.to_string()))?;
    scenes::io::write_atomic(&path, text.as_bytes())
}

fn progress_bar(show: bool, len: u64) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} frames, {per_sec}, ETA {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar
}

/// The dataset root's manifest path (for tools that inspect a dataset).
pub fn manifest_path(out: &Path) -> PathBuf {
    out.join(MANIFEST)
}
