//! The dataset job: scenes of a shard, rendered and written as a BOP split, resumable.
//!
//! Shard `i` of `n` renders scenes `i, i + n, i + 2n, ...`; every scene and frame is a pure
//! function of (preset, models, seed, scene index, view index), so the files are the same for
//! any `--threads` and any sharding. Resuming skips the frames that are complete on disk (see
//! `scenes::bop::writer`) and renders the rest, which gives the same bytes as an uninterrupted
//! run; a complete frame is never rewritten.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::mpsc::SyncSender;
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
use crate::frame::{Frame, FrameSettings, PreparedScene, SceneGeometry};
use crate::library::ModelLibrary;
use crate::models::load_run_models_with;

/// What to render.
#[derive(Debug, Clone)]
pub struct JobConfig {
    pub preset: Preset,
    /// The `--models` folder, when the preset's object set needs one.
    pub models_dir: Option<PathBuf>,
    /// The `--points` folder (YCB-Video's `models/`, `<name>/points.xyz`): the `ycbv` set is
    /// written in that frame ([`crate::models::load_run_models_with`]).
    pub points_dir: Option<PathBuf>,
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
    /// Whole job, model loading included.
    pub seconds: f64,
    /// From the first scene to the last file written.
    pub render_seconds: f64,
    pub stages: StageTimes,
    /// Annotated objects by visib_fract, in tenths (`[0, 0.1)`, ..., `[0.9, 1.0]`).
    pub visib_fract_histogram: [u64; 10],
}

/// Where the time went (ms; per frame unless named otherwise). Files are written on their
/// own thread, overlapping rendering, so the stages add up to more than the wall time.
#[derive(Debug, Clone, Default, Serialize)]
pub struct StageTimes {
    pub bvh_build_ms: f64,
    pub compose_ms_per_scene: f64,
    pub gbuffer_ms: f64,
    pub shade_ms: f64,
    pub sensor_ms: f64,
    pub annotate_ms: f64,
    pub write_ms: f64,
}

impl JobSummary {
    /// Frames per second of rendering and writing (model loading excluded).
    pub fn frames_per_second(&self) -> f64 {
        if self.render_seconds > 0.0 {
            self.frames_rendered as f64 / self.render_seconds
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
    /// `"ycbv points.xyz"` when the models and poses are in YCB-Video's frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    model_frame: Option<String>,
}

const MANIFEST: &str = "pam_render.json";

/// Runs the job. Returns the summary; errors name the file or setting at fault, and leave
/// every complete frame intact.
pub fn run_job(cfg: &JobConfig) -> Result<JobSummary> {
    let (shard_i, shard_n) = cfg.shard;
    if cfg.scenes == 0 {
        return Err(Error::Invalid(
            "--scenes 0: expected at least 1 scene (an empty dataset is not written)".into(),
        ));
    }
    if shard_n == 0 || shard_i >= shard_n {
        return Err(Error::Invalid(format!(
            "--shard {shard_i}/{shard_n}: expected I/N with 0 <= I < N"
        )));
    }
    let start = Instant::now();
    let preset = &cfg.preset;
    preset.validate()?;
    let mut run_models =
        load_run_models_with(preset, cfg.models_dir.as_deref(), cfg.points_dir.as_deref())?;
    let objects: Vec<(u32, String)> = run_models
        .targets
        .iter()
        .map(|m| (m.id, m.name.clone()))
        .collect();
    let frame = run_models
        .points_frame
        .then(|| "ycbv points.xyz".to_string());
    let new_manifest = check_manifest(cfg, objects, frame)?;

    // The dataset is self-contained: its models folder is written once (models_info.json
    // last, so its presence means the folder is complete).
    let models_dir = cfg.out.join("models");
    if !models_dir.join("models_info.json").exists() {
        // Folders without BOP symmetries (YCB-Video's) get them for the objects their dataset
        // lists as symmetric, so MSSD, MSPD and symmetric losses see them.
        let search = scenes::symmetry_finder::SymmetrySearch::default();
        scenes::listed_symmetries::fill_listed_symmetries(&mut run_models.targets, &search)?;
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
        depth_exr: preset.render.depth_exr,
        rgb_linear_exr: preset.render.rgb_linear_exr,
        ..Default::default()
    };
    let mut writer = SplitWriter::create(
        &cfg.out,
        &cfg.split,
        DatasetCamera::from_intrinsics(&intrinsics, depth_scale),
        options,
    )?;
    if preset.objects.set == scenes::preset::ObjectSet::Ycbv {
        write_ycbv_cameras(&cfg.out)?;
    }

    let mut summary = JobSummary::default();
    let t = Instant::now();
    let library = ModelLibrary::build(run_models.targets.objects, run_models.distractors);
    summary.stages.bvh_build_ms = t.elapsed().as_secs_f64() * 1e3;
    let composer = Composer::new(&library)?;
    let settings = FrameSettings::from_preset(preset);
    let views = preset.camera.views_per_scene;
    let my_scenes: Vec<u32> = (shard_i..cfg.scenes).step_by(shard_n as usize).collect();
    // Which frames are already complete, and a refusal before anything is rendered.
    let mut done = Vec::with_capacity(my_scenes.len());
    for &scene in &my_scenes {
        let d = writer.begin_scene(scene)?;
        if !d.is_empty() && !cfg.resume {
            return Err(Error::Invalid(format!(
                "{}: scene {scene} already has {} frames; pass --resume to finish the dataset, \
                 or choose another --out",
                writer.split_dir().display(),
                d.len()
            )));
        }
        done.push(d);
    }
    // The run is accepted: only now does a new dataset get its settings file, so that a
    // refused run leaves no settings behind for a later resume to trust.
    if let Some(text) = new_manifest {
        scenes::io::write_atomic(&cfg.out.join(MANIFEST), text.as_bytes())?;
    }
    let bar = progress_bar(cfg.progress, my_scenes.len() as u64 * views as u64);
    let render_start = Instant::now();

    // Encoding and writing files runs on its own thread, overlapping the next frame's
    // rendering; frames reach it in order, so the files are the same as a serial run's.
    let (tx, rx) = std::sync::mpsc::sync_channel::<WriteJob>(2);
    let writer_bar = bar.clone();
    let written = std::thread::scope(|s| -> Result<f64> {
        let handle = s.spawn(move || -> Result<f64> {
            let mut busy = 0.0;
            for job in rx {
                let t = Instant::now();
                match job {
                    WriteJob::Frame {
                        scene,
                        view,
                        frame,
                        camera,
                    } => {
                        let masks: Vec<_> =
                            frame.annotations.iter().map(|a| a.mask.clone()).collect();
                        let masks_visib: Vec<_> = frame
                            .annotations
                            .iter()
                            .map(|a| a.mask_visib.clone())
                            .collect();
                        let images = FrameImages {
                            rgb: &frame.rgb,
                            rgb_linear: frame.rgb_linear.as_ref(),
                            depth_mm: Some(&frame.depth_mm),
                            masks: &masks,
                            masks_visib: &masks_visib,
                        };
                        let annotations = FrameAnnotations {
                            camera,
                            gt: frame.annotations.iter().map(|a| a.gt).collect(),
                            gt_info: frame.annotations.iter().map(|a| a.info).collect(),
                        };
                        writer.write_frame(scene, view, &images, annotations)?;
                        writer_bar.inc(1);
                    }
                    WriteJob::FinishScene(scene) => writer.finish_scene(scene)?,
                }
                busy += t.elapsed().as_secs_f64();
            }
            writer.finish()?;
            Ok(busy)
        });
        let rendered = render_scenes(
            &RenderLoop {
                cfg,
                composer: &composer,
                library: &library,
                settings: &settings,
                scenes: &my_scenes,
                done: &done,
                bar: &bar,
                tx,
            },
            &mut summary,
        );
        // The writer's error (a full disk, say) is the cause when both failed.
        let busy = handle
            .join()
            .map_err(|_| Error::Invalid("the writer thread panicked".into()))??;
        rendered?;
        Ok(busy)
    })?;
    bar.finish_and_clear();
    summary.seconds = start.elapsed().as_secs_f64();
    summary.render_seconds = render_start.elapsed().as_secs_f64();
    let per_frame = |s: f64| {
        if summary.frames_rendered > 0 {
            s * 1e3 / summary.frames_rendered as f64
        } else {
            0.0
        }
    };
    summary.stages.write_ms = per_frame(written);
    summary.stages.gbuffer_ms = per_frame(summary.stages.gbuffer_ms);
    summary.stages.shade_ms = per_frame(summary.stages.shade_ms);
    summary.stages.sensor_ms = per_frame(summary.stages.sensor_ms);
    summary.stages.annotate_ms = per_frame(summary.stages.annotate_ms);
    Ok(summary)
}

/// What the writer thread is asked to do.
enum WriteJob {
    Frame {
        scene: u32,
        view: u32,
        frame: Box<Frame>,
        camera: CameraEntry,
    },
    FinishScene(u32),
}

struct RenderLoop<'a> {
    cfg: &'a JobConfig,
    composer: &'a Composer<'a>,
    library: &'a ModelLibrary,
    settings: &'a FrameSettings,
    scenes: &'a [u32],
    done: &'a [BTreeSet<u32>],
    bar: &'a ProgressBar,
    tx: SyncSender<WriteJob>,
}

/// Composes and renders the shard's scenes, handing frames to the writer. Returns early
/// (without error) when the writer has stopped: its error is reported instead.
fn render_scenes(l: &RenderLoop, summary: &mut JobSummary) -> Result<()> {
    let preset = &l.cfg.preset;
    let views = preset.camera.views_per_scene;
    let intrinsics = preset.intrinsics();
    for (&scene, done) in l.scenes.iter().zip(l.done) {
        summary.scenes += 1;
        let todo: Vec<u32> = (0..views).filter(|v| !done.contains(v)).collect();
        summary.frames_skipped += (views as usize - todo.len()) as u64;
        l.bar.inc((views as usize - todo.len()) as u64);
        if todo.is_empty() {
            continue;
        }
        let t = Instant::now();
        let layout = l.composer.compose(preset, l.cfg.seed, scene as u64)?;
        let geometry = SceneGeometry::new(&layout);
        let prepared = PreparedScene::new(l.library, &layout, &geometry, preset.render.integrator);
        summary.stages.compose_ms_per_scene += t.elapsed().as_secs_f64() * 1e3;
        for v in todo {
            let view = &layout.views[v as usize];
            let frame = prepared.render(view, l.settings, l.cfg.seed, scene as u64, v as u64)?;
            for a in &frame.annotations {
                let bin = ((a.info.visib_fract * 10.0) as usize).min(9);
                summary.visib_fract_histogram[bin] += 1;
            }
            summary.annotations += frame.annotations.len() as u64;
            summary.frames_rendered += 1;
            let tm = frame.timings;
            summary.stages.gbuffer_ms += tm.gbuffer_s;
            summary.stages.shade_ms += tm.shade_s;
            summary.stages.sensor_ms += tm.sensor_s;
            summary.stages.annotate_ms += tm.annotate_s;
            let mut camera = CameraEntry::new(&intrinsics, preset.camera.depth_scale);
            camera.cam_w2c = Some(view.camera.world_to_camera);
            if l.tx
                .send(WriteJob::Frame {
                    scene,
                    view: v,
                    frame: Box::new(frame),
                    camera,
                })
                .is_err()
            {
                return Ok(());
            }
        }
        if l.tx.send(WriteJob::FinishScene(scene)).is_err() {
            return Ok(());
        }
    }
    let composed =
        summary.scenes - l.done.iter().filter(|d| d.len() == views as usize).count() as u64;
    if composed > 0 {
        summary.stages.compose_ms_per_scene /= composed as f64;
    }
    Ok(())
}

/// Checks an existing manifest against this run, or returns the text of a new one. A folder
/// whose split already holds files but has no manifest is refused: its settings are unknown,
/// so neither a resume nor a new run may add to it.
fn check_manifest(
    cfg: &JobConfig,
    objects: Vec<(u32, String)>,
    model_frame: Option<String>,
) -> Result<Option<String>> {
    let manifest = Manifest {
        generator: format!("pam-render {}", env!("CARGO_PKG_VERSION")),
        preset_toml: cfg.preset.to_toml_string()?,
        seed: cfg.seed,
        scenes: cfg.scenes,
        split: cfg.split.clone(),
        objects,
        model_frame,
    };
    let path = cfg.out.join(MANIFEST);
    if path.exists() {
        let existing: Manifest = scenes::io::read_json(&path)?;
        if existing != manifest {
            return Err(Error::format(
                &path,
                "document",
                "this folder holds a dataset made with other settings (preset, seed, scene \
                 count, split, objects or model frame differ); choose another --out",
            ));
        }
        return Ok(None);
    }
    let split_dir = cfg.out.join(&cfg.split);
    if holds_files(&split_dir)? {
        return Err(Error::Invalid(format!(
            "{}: holds frames but no {MANIFEST}, so the settings they were made with are \
             unknown; choose another --out",
            split_dir.display()
        )));
    }
    let text =
        serde_json::to_string_pretty(&manifest).map_err(|e| Error::Invalid(e.to_string()))?;
    Ok(Some(text))
}

/// BOP ycbv's two extra camera files: `camera_uw.json` (YCB-Video camera 1, the University of
/// Washington's, videos 0000-0059 and the synthetic frames) and `camera_cmu.json` (camera 2,
/// Carnegie Mellon's, videos 0060 and later), at 640x480 and depth_scale 0.1 as BOP ships them;
/// bop_toolkit's `dataset_params` looks for them.
fn write_ycbv_cameras(root: &std::path::Path) -> Result<()> {
    for (name, k) in [
        ("camera_uw.json", scenes::Intrinsics::YCBV_CAMERA_1),
        ("camera_cmu.json", scenes::Intrinsics::YCBV_CAMERA_2),
    ] {
        let text = DatasetCamera::from_intrinsics(&k, 0.1).to_json()?;
        scenes::io::write_atomic(&root.join(name), text.as_bytes())?;
    }
    Ok(())
}

/// Whether `split_dir` holds a file in a scene folder or one level below it (the images).
fn holds_files(split_dir: &std::path::Path) -> Result<bool> {
    let entries = |d: &std::path::Path| -> Result<Vec<std::path::PathBuf>> {
        match std::fs::read_dir(d) {
            Ok(it) => it
                .map(|e| e.map(|e| e.path()).map_err(|e| Error::io(d, e)))
                .collect(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
            Err(e) => Err(Error::io(d, e)),
        }
    };
    for scene in entries(split_dir)? {
        if !scene.is_dir() {
            continue;
        }
        for p in entries(&scene)? {
            if p.is_file() || (p.is_dir() && entries(&p)?.iter().any(|f| f.is_file())) {
                return Ok(true);
            }
        }
    }
    Ok(false)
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
