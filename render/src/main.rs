//! `pam-render`: the dataset-generation CLI.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use pam_render::bench::{BenchConfig, run_bench};
use pam_render::cloud_views::{CloudViewsConfig, ViewFrame, ViewScale, render_cloud_views};
use pam_render::job::{JobConfig, run_job};
use pam_render::preview::{PreviewConfig, write_preview};
use scenes::preset::Preset;

const EXAMPLES: &str = "\
Examples:
  # 10 scenes of the built-in objects (no files needed), 5 views each, into datasets/demo
  pam-render --preset builtin --out datasets/demo --scenes 10

  # YCB-Video objects after BlenderProc's ycbv recipe, 4 machines, this is machine 2
  pam-render --preset ycbv --models ../shared/meshes/ycbv --out /data/ycbv_pbr \\
             --scenes 2000 --seed 7 --shard 2/4

  # the same in YCB-Video's frame (models and poses as YCB-Video and BOP ycbv have them)
  pam-render --preset ycbv --models ../shared/meshes/ycbv \
             --points ../shared/real/YCB_Video_Dataset/models --out /data/ycbv_pbr

  # finish a run that was killed (same arguments plus --resume)
  pam-render --preset builtin --out datasets/demo --scenes 10 --resume

  # look at one frame: RGB | depth | masks in one PNG
  pam-render preview --preset builtin --out preview.png

  # speed: BVH build, primary Mrays/s, frames/s end to end (640x480, ycbv settings)
  pam-render bench --json

  # the path tracer's speed: 16 paths per pixel, depth 4, in the ycbv_pbr room
  pam-render bench --preset ycbv_pbr --integrator path --spp 16 --max-depth 4

  # a point-cloud classification set of rendered single-object views (see clouds --help)
  pam-render clouds --out datasets/clouds

  # look at a dataset in a browser: distributions and frames (see report --help)
  pam-render report datasets/demo --out datasets/demo-report";

const CLOUDS_EXAMPLES: &str = "\
Examples:
  # 100 views of each built-in object, 1024 points each, 80/20 train/test split by view
  pam-render clouds --out datasets/clouds

  # the YCB-Video models, 200 views each, 2048 points, another seed
  pam-render clouds --models ../shared/meshes/ycbv --out datasets/ycbv_clouds \\
                    --views 200 --points 2048 --seed 3

  # ModelNet-like: the points in each model's own axes and sizes kept (divided by 100 mm,
  # read them with pam-train classify --keep-scale)
  pam-render clouds --models ../shared/meshes/ycbv --out datasets/ycbv_aligned \\
                    --frame object --scale-mm 100

  # two objects only, by name or BOP id, for a quick look
  pam-render clouds --out /tmp/clouds --objects can,mug --views 5

The set is in the modelnet40_normal_resampled layout (modelnet40_shape_names.txt,
modelnet40_train.txt, modelnet40_test.txt, <class>/<class>_NNNN.txt with x,y,z,nx,ny,nz lines),
read back by scenes::clouds::ClassCloudSet::open and by PointNet++'s ModelNetDataset.";

/// Ray-traced BOP datasets of cluttered, occluded scenes (RGB, depth, amodal and visible
/// masks, exact poses), on CPUs, reproducible from a seed.
#[derive(Parser, Debug)]
#[command(name = "pam-render", version, after_help = EXAMPLES, args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    render: RenderArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render one frame and write RGB, colourised depth and a mask overlay side by side as PNG.
    Preview(PreviewArgs),
    /// Measure BVH build time, primary-ray throughput and end-to-end frames/s.
    Bench(BenchArgs),
    /// Render single-object views and write their back-projected depth as a point-cloud
    /// classification set (one class per object, modelnet40_normal_resampled layout).
    #[command(after_help = CLOUDS_EXAMPLES)]
    Clouds(CloudsArgs),
    /// Find each model's symmetries from its mesh and compare them with what the folder
    /// declares and with DenseFusion's and BOP's lists; optionally write a models_info.json.
    #[command(after_help = MODELS_INFO_EXAMPLES)]
    ModelsInfo(ModelsInfoArgs),
    /// Write one frame as a Mitsuba 3 scene (XML, PLY meshes, textures), optionally with
    /// pam's own path-traced render of it, to check the path tracer against Mitsuba.
    #[command(after_help = EXPORT_EXAMPLES)]
    ExportMitsuba(ExportArgs),
    /// Write an HTML report of a BOP dataset: distributions (visible fraction, instances per
    /// frame, camera distance and elevation, instances per object) and a grid of frames with
    /// RGB and ground-truth axes, depth and masks, filterable by object.
    #[command(after_help = REPORT_EXAMPLES)]
    Report(ReportArgs),
}

const REPORT_EXAMPLES: &str = "Examples:
  # the quickstart's training set; open report/dataset/index.html in a browser
  pam-render report quickstart/data/train --out report/dataset
  # one split of a dataset with several, 96 frames in the grid
  pam-render report datasets/demo --split train_pbr --out /tmp/demo-report --max-frames 96";

#[derive(Args, Debug)]
struct ReportArgs {
    /// A BOP split folder (scene folders 000000, ...) or a dataset root holding splits.
    dataset: PathBuf,
    /// The split of a dataset root (needed when it holds several).
    #[arg(long)]
    split: Option<String>,
    /// Folder to write (index.html, dataset.svg, thumbs/).
    #[arg(long)]
    out: PathBuf,
    /// Frames in the grid, spread evenly over the split.
    #[arg(long, default_value_t = 48)]
    max_frames: usize,
}

const EXPORT_EXAMPLES: &str = "Examples:
  # view 0 of scene 0 of the ycbv_pbr preset, with pam's render at 1024 spp beside it
  pam-render export-mitsuba --preset ycbv_pbr --models ../shared/meshes/ycbv \\
                            --seed 0 --scene 0 --view 0 --out /tmp/frame --render-spp 1024
  # then: mitsuba -m llvm_ad_rgb /tmp/frame/scene.xml   (see render/reference/README.md)";

#[derive(Args, Debug)]
struct ExportArgs {
    #[command(flatten)]
    common: SceneArgs,
    /// Folder to write (scene.xml, meshes/, textures/, frame.json).
    #[arg(long)]
    out: PathBuf,
    /// Scene index.
    #[arg(long, default_value_t = 0)]
    scene: u32,
    /// View index within the scene.
    #[arg(long, default_value_t = 0)]
    view: u32,
    /// Mitsuba's samples per pixel, written into scene.xml.
    #[arg(long, default_value_t = 1024)]
    spp: u32,
    /// Also render the frame with pam at this many samples per pixel (pam.exr, instance.png).
    #[arg(long)]
    render_spp: Option<u32>,
    /// Make every surface Lambertian (specular and metallic 0, objects and room), the
    /// materials that both renderers model identically.
    #[arg(long)]
    lambert: bool,
}

const MODELS_INFO_EXAMPLES: &str = "Examples:
  # the symmetries of the YCB-Video meshes, as a table
  pam-render models-info ../shared/meshes/ycbv
  # a models_info.json with the symmetries found (geometry alone: review the textured ones)
  pam-render models-info datasets/lm --out lm_models_info.json";

#[derive(Args, Debug)]
struct ModelsInfoArgs {
    /// Models folder (BOP `models/` + models_info.json, or YCB-Video `<name>/textured.obj`).
    dir: PathBuf,
    /// Write a models_info.json with the symmetries found here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The Hausdorff threshold as a fraction of each model's diameter.
    #[arg(long, default_value_t = scenes::symmetry_finder::SymmetrySearch::default().tolerance_fraction)]
    tolerance: f64,
}

#[derive(Args, Debug, Clone)]
struct SceneArgs {
    /// A shipped preset (builtin, ycbv, lm) or a preset TOML file.
    #[arg(long, default_value = "builtin")]
    preset: String,
    /// Models folder (BOP `models/` + models_info.json, or YCB-Video `<name>/textured.obj`);
    /// needed by the ycbv, lm and folder object sets.
    #[arg(long)]
    models: Option<PathBuf>,
    /// Run seed: every random choice flows from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores). The output does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args, Debug)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Dataset root to write (camera.json, models/, the split folder).
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Number of scenes in the dataset.
    #[arg(long, default_value_t = 10)]
    scenes: u32,
    /// YCB-Video's models folder (`<name>/points.xyz`): with the ycbv preset, write the models
    /// and every pose in the frame YCB-Video's and BOP ycbv's poses use (default: that frame
    /// when --models holds the points.xyz files, else the meshes' own).
    #[arg(long)]
    points: Option<PathBuf>,
    /// Views per scene (default: the preset's).
    #[arg(long)]
    views: Option<u32>,
    /// Split folder name.
    #[arg(long, default_value = "train_pbr")]
    split: String,
    /// Render only scenes I, I+N, I+2N, ... (0-based I), e.g. `--shard 3/8`.
    #[arg(long, default_value = "0/1", value_parser = parse_shard)]
    shard: (u32, u32),
    /// Finish a killed run: frames already complete on disk are kept, the rest rendered.
    #[arg(long)]
    resume: bool,
}

#[derive(Args, Debug)]
struct PreviewArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// PNG file to write.
    #[arg(long)]
    out: PathBuf,
    /// Scene index.
    #[arg(long, default_value_t = 0)]
    scene_index: u32,
    /// View index within the scene.
    #[arg(long, default_value_t = 0)]
    view: u32,
}

/// `--frame`, as [`ViewFrame`].
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum FrameArg {
    /// The camera's axes: every view in a random orientation.
    Camera,
    /// The object model's own axes, as ModelNet40's aligned shapes.
    Object,
}

impl From<FrameArg> for ViewFrame {
    fn from(f: FrameArg) -> Self {
        match f {
            FrameArg::Camera => ViewFrame::Camera,
            FrameArg::Object => ViewFrame::Object,
        }
    }
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum IntegratorArg {
    Direct,
    Path,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Preset to measure (default ycbv: 10 objects, 640x480; rendered at 1 spp with shadows).
    #[arg(long, default_value = "ycbv")]
    preset: String,
    /// Models folder; without it the built-in objects stand in for the preset's set.
    #[arg(long)]
    models: Option<PathBuf>,
    /// Frames rendered and written for the end-to-end figure.
    #[arg(long, default_value_t = 20)]
    frames: u32,
    /// Integrator to measure (default: the preset's).
    #[arg(long, value_enum)]
    integrator: Option<IntegratorArg>,
    /// Samples per pixel (default: 1 for direct, the preset's for path).
    #[arg(long)]
    spp: Option<u32>,
    /// Path depth for the path tracer (default: the preset's).
    #[arg(long)]
    max_depth: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct CloudsArgs {
    /// Root folder of the set to write.
    #[arg(long)]
    out: PathBuf,
    /// Models folder (BOP `models/` + models_info.json, or YCB-Video `<name>/textured.obj`);
    /// without it the built-in objects are rendered.
    #[arg(long)]
    models: Option<PathBuf>,
    /// Only these objects, by name or BOP id, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    objects: Option<Vec<scenes::catalogue::ObjectRef>>,
    /// Views per object; the first 80% are the train split, the rest test.
    #[arg(long, default_value_t = 100)]
    views: u32,
    /// Points per cloud (padded by repetition when fewer pixels are visible).
    #[arg(long, default_value_t = 1024)]
    points: usize,
    /// Views with fewer visible object pixels are skipped.
    #[arg(long, default_value_t = 100)]
    min_pixels: usize,
    /// Run seed: every random choice flows from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The axes the points are written in: `camera` (each view in a random orientation) or
    /// `object` (the model's own axes, aligned as ModelNet40's shapes are).
    #[arg(long, value_enum, default_value_t = FrameArg::Camera)]
    frame: FrameArg,
    /// Divide the centred points by this length in mm instead of the cloud's own radius, so
    /// the clouds keep their sizes (e.g. 100).
    #[arg(long)]
    scale_mm: Option<f64>,
    /// Worker threads (default: all cores). The output does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

fn parse_shard(s: &str) -> Result<(u32, u32), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("{s:?}: expected I/N, e.g. 0/4"))?;
    let i: u32 = i
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: I is not a number"))?;
    let n: u32 = n
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: N is not a number"))?;
    if n == 0 || i >= n {
        return Err(format!("{s:?}: expected 0 <= I < N"));
    }
    Ok((i, n))
}

fn set_threads(threads: Option<usize>) -> Result<(), String> {
    if let Some(t) = threads {
        if t == 0 {
            return Err("--threads must be at least 1".into());
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The dataset report of `dataset` (a split or a dataset root), with the objects' names and
/// diameters when the dataset has its models folder.
fn write_dataset_report(
    dataset: &std::path::Path,
    split: Option<&str>,
    out: &std::path::Path,
    max_frames: usize,
) -> scenes::Result<pam_report::dataset::DatasetReport> {
    use pam_report::dataset::{DatasetReportOptions, object_labels, resolve_split};
    let (split_dir, models) = resolve_split(dataset, split)?;
    let mut options = DatasetReportOptions {
        max_frames,
        ..Default::default()
    };
    if let Some(models) = models {
        (options.names, options.diameters_mm) = object_labels(&models)?;
    }
    pam_report::dataset::write_dataset_report(&split_dir, out, &options)
}

fn main() -> ExitCode {
    scenes::logging::init_cli();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Some(Command::Report(a)) => {
            let report = write_dataset_report(&a.dataset, a.split.as_deref(), &a.out, a.max_frames)
                .map_err(|e| e.to_string())?;
            println!(
                "report: {} frames, {} instances, {} shown; open {}",
                report.stats.frames,
                report.stats.instances,
                report.frames_shown,
                report.index.display()
            );
        }
        Some(Command::Preview(a)) => {
            set_threads(a.scene.threads)?;
            let preset = Preset::resolve(&a.scene.preset).map_err(|e| e.to_string())?;
            let cfg = PreviewConfig {
                preset,
                models_dir: a.scene.models,
                seed: a.scene.seed,
                scene: a.scene_index,
                view: a.view,
            };
            write_preview(&cfg, &a.out).map_err(|e| e.to_string())?;
            println!("wrote {}", a.out.display());
        }
        Some(Command::ExportMitsuba(a)) => {
            set_threads(a.common.threads)?;
            let mut preset = Preset::resolve(&a.common.preset).map_err(|e| e.to_string())?;
            if a.lambert {
                pam_render::export_mitsuba::make_lambertian(&mut preset);
            }
            let cfg = pam_render::export_mitsuba::ExportConfig {
                preset,
                models_dir: a.common.models,
                seed: a.common.seed,
                scene: u64::from(a.scene),
                view: a.view,
                out: a.out.clone(),
                mitsuba_spp: a.spp,
                render_spp: a.render_spp,
            };
            let summary =
                pam_render::export_mitsuba::export_mitsuba(&cfg).map_err(|e| e.to_string())?;
            println!(
                "wrote {}: {} shapes, {} emitters{}",
                a.out.join("scene.xml").display(),
                summary.instances,
                summary.emitters,
                summary
                    .render_s
                    .map_or(String::new(), |t| format!(", pam.exr rendered in {t:.2} s"))
            );
        }
        Some(Command::Bench(a)) => {
            set_threads(a.threads)?;
            let preset = Preset::resolve(&a.preset).map_err(|e| e.to_string())?;
            let cfg = BenchConfig {
                preset,
                models_dir: a.models,
                frames: a.frames,
                integrator: a.integrator.map(|i| match i {
                    IntegratorArg::Direct => scenes::preset::Integrator::Direct,
                    IntegratorArg::Path => scenes::preset::Integrator::Path,
                }),
                samples_per_pixel: a.spp,
                max_depth: a.max_depth,
            };
            let report = run_bench(&cfg).map_err(|e| e.to_string())?;
            if a.json {
                println!(
                    "{}",
                    serde_json::to_string(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", report.table());
            }
        }
        Some(Command::Clouds(a)) => {
            set_threads(a.threads)?;
            let cfg = CloudViewsConfig {
                models_dir: a.models,
                objects: a.objects,
                out: a.out.clone(),
                views: a.views,
                points: a.points,
                seed: a.seed,
                min_pixels: a.min_pixels,
                frame: a.frame.into(),
                scale: a.scale_mm.map_or(ViewScale::UnitSphere, ViewScale::FixedMm),
                progress: true,
                ..Default::default()
            };
            let summary = render_cloud_views(&cfg).map_err(|e| e.to_string())?;
            print!("{}", summary.report());
            println!("set: {}", a.out.display());
        }
        Some(Command::ModelsInfo(a)) => {
            let options = scenes::symmetry_finder::SymmetrySearch {
                tolerance_fraction: a.tolerance,
                ..Default::default()
            };
            let table =
                pam_render::symmetries::models_info_report(&a.dir, a.out.as_deref(), &options)
                    .map_err(|e| e.to_string())?;
            print!("{table}");
        }
        None => {
            let a = cli.render;
            set_threads(a.scene.threads)?;
            let mut preset = Preset::resolve(&a.scene.preset).map_err(|e| e.to_string())?;
            if let Some(v) = a.views {
                preset.camera.views_per_scene = v;
            }
            let out = a.out.ok_or("--out DIR is required")?;
            let cfg = JobConfig {
                preset,
                models_dir: a.scene.models,
                points_dir: a.points,
                out: out.clone(),
                split: a.split,
                scenes: a.scenes,
                seed: a.scene.seed,
                shard: a.shard,
                resume: a.resume,
                progress: true,
            };
            tracing::info!(
                "rendering {} scenes (shard {}/{}) with preset {:?} into {}",
                cfg.scenes,
                cfg.shard.0,
                cfg.shard.1,
                cfg.preset.name,
                out.display()
            );
            let summary = run_job(&cfg).map_err(|e| e.to_string())?;
            print!("{}", summary.report());
            println!("dataset: {} (split {})", out.display(), cfg.split);
        }
    }
    Ok(())
}
