//! End-to-end dataset runs: ground truth agrees with the images, the bytes do not depend on
//! threads, shards or resuming, and bad input gives clear errors without losing frames.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::DVec3;
use pam_render::job::{JobConfig, JobSummary, run_job};
use scenes::bop::BopSplit;
use scenes::catalogue::{Catalogue, CatalogueOptions};
use scenes::preset::Preset;

mod common;
use common::closest_hit;

/// The built-in preset, shrunk so a run takes a second or two.
fn small_preset() -> Preset {
    let mut p = Preset::builtin("builtin").unwrap();
    p.render.image_size_px = Some([160, 120]);
    p.render.samples_per_pixel = 1;
    p.camera.views_per_scene = 2;
    p
}

fn config(out: &Path, scenes: u32) -> JobConfig {
    JobConfig {
        preset: small_preset(),
        models_dir: None,
        points_dir: None,
        out: out.to_path_buf(),
        split: "train_pbr".into(),
        scenes,
        seed: 11,
        shard: (0, 1),
        resume: false,
        progress: false,
    }
}

fn run_with_threads(cfg: &JobConfig, threads: usize) -> scenes::Result<JobSummary> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| run_job(cfg))
}

/// Every file under `dir`, by relative path.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(v == &fb[k], "{} differs", k.display());
    }
}

#[test]
fn ground_truth_agrees_with_the_images() {
    // Full 640x480 frames: at a quarter of that, thin objects are a few pixels wide and
    // most of their vertices sit on the silhouette's boundary.
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(dir.path(), 2);
    cfg.preset.render.image_size_px = None;
    cfg.preset.render.depth_exr = true;
    let (w, h) = (640u32, 480u32);
    let summary = run_job(&cfg).unwrap();
    assert_eq!(summary.frames_rendered, 4);
    let models = Catalogue::load(dir.path(), &CatalogueOptions::default()).unwrap();
    let split = BopSplit::open(&dir.path().join("train_pbr")).unwrap();
    let (mut inside, mut projected, mut depth_checked) = (0usize, 0usize, 0usize);
    for scene_id in split.scene_ids().unwrap() {
        let scene = split.scene(scene_id).unwrap();
        for im in scene.image_ids() {
            let cam = scene.camera(im).unwrap();
            let k = cam.intrinsics(w, h).unwrap();
            let depth = scene.load_depth_mm(im).unwrap();
            let exact =
                scenes::bop::read_depth_exr(&scene.dir().join(format!("depth_exr/{im:06}.exr")))
                    .unwrap();
            for (gt_id, gt) in scene.gt(im).iter().enumerate() {
                let mesh = &models.get(gt.obj_id).unwrap().mesh;
                let mask = scene.load_mask(im, gt_id).unwrap();
                let visib = scene.load_mask_visib(im, gt_id).unwrap();
                // Model vertices, posed and projected with cam_K, fall inside the amodal mask.
                for p in &mesh.positions {
                    let c = gt.pose.transform_point(p.as_dvec3());
                    let Some(uv) = k.project(c) else { continue };
                    let (u, v) = (uv.x.round(), uv.y.round());
                    if u < 0.0 || v < 0.0 || u >= w as f64 || v >= h as f64 {
                        continue;
                    }
                    projected += 1;
                    // Masks sample the silhouette at pixel centres, so a point within half a
                    // pixel of the outline may round to a centre just outside it: accept the
                    // pixel or one of its 8 neighbours.
                    let (u, v) = (u as i64, v as i64);
                    let near = (-1..=1).any(|dv| {
                        (-1..=1).any(|du| {
                            let (x, y) = (u + du, v + dv);
                            x >= 0
                                && y >= 0
                                && x < w as i64
                                && y < h as i64
                                && mask.get_pixel(x as u32, y as u32)[0] == 255
                        })
                    });
                    inside += near as usize;
                }
                // At visible pixels the depth image holds the posed model's z (up to the
                // 0.1 mm quantum), found by intersecting the model's triangles in f64.
                let visible: Vec<(u32, u32)> = visib
                    .enumerate_pixels()
                    .filter(|p| p.2[0] == 255)
                    .map(|p| (p.0, p.1))
                    .step_by(7)
                    .collect();
                for &(u, v) in visible.iter().take(25) {
                    let d_cam = k.ray_direction(u as f64, v as f64);
                    let inv = gt.pose.inverse();
                    let (o, d) = (
                        inv.transform_point(DVec3::ZERO),
                        inv.transform_vector(d_cam),
                    );
                    let t = closest_hit(mesh, o, d);
                    let z = depth.get_pixel(u, v)[0] as f64;
                    assert!(
                        t.is_finite(),
                        "scene {scene_id} image {im} object {gt_id}: pixel ({u},{v}) misses the model"
                    );
                    assert!(
                        (z - t).abs() <= 0.06,
                        "pixel ({u},{v}): depth {z} mm, model z {t} mm"
                    );
                    // The EXR holds the unquantised z-depth.
                    let z_exr = exact.get_pixel(u, v)[0] as f64;
                    assert!(
                        (z_exr - t).abs() <= 0.01,
                        "pixel ({u},{v}): EXR depth {z_exr} mm, model z {t} mm"
                    );
                    depth_checked += 1;
                }
            }
        }
    }
    assert!(
        projected > 1000 && depth_checked > 50,
        "{projected} points, {depth_checked} depths"
    );
    let share = inside as f64 / projected as f64;
    assert!(
        share >= 0.99,
        "{:.2} % of projected model points fall inside mask/",
        share * 100.0
    );
}

#[test]
fn bytes_do_not_depend_on_threads_or_shards() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    run_with_threads(&config(a.path(), 3), 1).unwrap();
    run_with_threads(&config(b.path(), 3), 2).unwrap();
    assert_same_files(a.path(), b.path());
    for i in [1, 0] {
        let mut cfg = config(c.path(), 3);
        cfg.shard = (i, 2);
        run_with_threads(&cfg, 2).unwrap();
    }
    assert_same_files(a.path(), c.path());
}

#[test]
fn resume_finishes_a_killed_run_identically_and_keeps_finished_frames() {
    let (full, killed) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run_job(&config(full.path(), 2)).unwrap();
    run_job(&config(killed.path(), 2)).unwrap();
    // A kill during scene 1: its second frame's images were being written (a temporary file
    // left behind, the RGB missing) and no JSON had recorded it yet.
    let s1 = killed.path().join("train_pbr/000001");
    std::fs::remove_file(s1.join("rgb/000001.png")).unwrap();
    std::fs::write(s1.join("rgb/.000001.png.123-0.tmp"), b"half").unwrap();
    // Frame 0 of scene 0 is finished: make it old so a rewrite would show.
    let finished = killed.path().join("train_pbr/000000/rgb/000000.png");
    let old = std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000);
    std::fs::File::options()
        .write(true)
        .open(&finished)
        .unwrap()
        .set_modified(old)
        .unwrap();

    let err = run_job(&config(killed.path(), 2)).unwrap_err().to_string();
    assert!(err.contains("--resume"), "{err}");
    let mut cfg = config(killed.path(), 2);
    cfg.resume = true;
    let summary = run_job(&cfg).unwrap();
    assert_eq!((summary.frames_rendered, summary.frames_skipped), (1, 3));
    assert_same_files(full.path(), killed.path());
    assert_eq!(
        std::fs::metadata(&finished).unwrap().modified().unwrap(),
        old,
        "a finished frame was rewritten"
    );
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    // Unknown object names in the preset.
    let mut cfg = config(&dir.path().join("a"), 1);
    cfg.preset = Preset::from_toml_str(
        "name = \"x\"\n[objects]\nset = \"builtin\"\nselect = [\"can\", \"no_such_object\"]\n",
        "x.toml",
    )
    .unwrap();
    let e = run_job(&cfg).unwrap_err().to_string();
    assert!(e.contains("no_such_object") && e.contains("can"), "{e}");

    // A preset that needs a models folder, without one, and with a missing one.
    let mut cfg = config(&dir.path().join("b"), 1);
    cfg.preset = Preset::builtin("ycbv").unwrap();
    let e = run_job(&cfg).unwrap_err().to_string();
    assert!(e.contains("--models"), "{e}");
    cfg.models_dir = Some(dir.path().join("missing"));
    let e = run_job(&cfg).unwrap_err().to_string();
    assert!(e.contains("missing"), "{e}");

    // An unloadable mesh in a BOP models folder.
    let models = dir.path().join("bad_models/models");
    std::fs::create_dir_all(&models).unwrap();
    std::fs::write(
        models.join("obj_000001.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\n",
    )
    .unwrap();
    std::fs::write(
        models.join("models_info.json"),
        r#"{"1": {"diameter": 1, "min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1, "size_y": 1, "size_z": 1}}"#,
    )
    .unwrap();
    let mut cfg = config(&dir.path().join("c"), 1);
    cfg.preset.objects.set = scenes::preset::ObjectSet::Folder;
    cfg.models_dir = Some(dir.path().join("bad_models"));
    let e = run_job(&cfg).unwrap_err().to_string();
    assert!(e.contains("obj_000001.ply"), "{e}");

    // An output "folder" that is a file.
    let file = dir.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let e = run_job(&config(&file.join("out"), 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("file"), "{e}");
}

#[test]
fn a_dataset_without_its_settings_file_is_refused_and_left_as_it_is() {
    let dir = tempfile::tempdir().unwrap();
    run_job(&config(dir.path(), 2)).unwrap();
    let manifest = dir.path().join("pam_render.json");
    std::fs::remove_file(&manifest).unwrap();
    let before = files(dir.path());
    // Neither a run with another seed nor a resume with the right one may add to it.
    let mut other = config(dir.path(), 2);
    other.seed = 12;
    let mut resume = config(dir.path(), 2);
    resume.resume = true;
    for cfg in [other, resume] {
        let e = run_job(&cfg).unwrap_err().to_string();
        assert!(
            e.contains("train_pbr") && e.contains("pam_render.json"),
            "{e}"
        );
        assert!(!manifest.exists(), "a refused run wrote pam_render.json");
        assert!(
            files(dir.path()) == before,
            "a refused run changed the folder"
        );
    }
}

#[test]
fn zero_scenes_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let e = run_job(&config(&dir.path().join("out"), 0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("--scenes 0"), "{e}");
    assert!(!dir.path().join("out/pam_render.json").exists());
}

/// A full disk: the job stops with an error naming the file, and every frame it had finished
/// is still whole (it reads back). Needs a small tmpfs, so it runs only where `mount` works
/// (as root on Linux); elsewhere it says so and returns.
#[test]
fn full_disk_is_an_error_and_loses_no_finished_frame() {
    let mnt = tempfile::tempdir().unwrap();
    let ok = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=400k", "tmpfs"])
        .arg(mnt.path())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!("skipping: cannot mount a tmpfs here");
        return;
    }
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(self.0).status();
        }
    }
    let _guard = Unmount(mnt.path());
    let err = run_job(&config(mnt.path(), 4)).unwrap_err().to_string();
    assert!(
        err.contains("No space left") || err.contains("space"),
        "{err}"
    );
    let split = mnt.path().join("train_pbr");
    if let Ok(split) = BopSplit::open(&split) {
        for s in split.scene_ids().unwrap() {
            let scene = split.scene(s).unwrap();
            for im in scene.image_ids() {
                scene.load_rgb(im).unwrap();
                scene.load_depth_mm(im).unwrap();
            }
        }
    }
}

/// [`config`] path traced, with the ceiling light, metallic objects and both EXR outputs.
fn path_config(out: &Path, scenes: u32) -> JobConfig {
    let mut cfg = config(out, scenes);
    let p = &mut cfg.preset;
    p.render.integrator = scenes::preset::Integrator::Path;
    p.render.samples_per_pixel = 2;
    p.render.max_depth = 3;
    p.render.rgb_linear_exr = true;
    p.render.depth_exr = true;
    p.lighting.ceiling = Some(scenes::preset::CeilingLight::default());
    p.materials.metallic = scenes::preset::Range::new(0.0, 1.0);
    cfg
}

#[test]
fn path_tracing_keeps_the_bytes_for_any_threads_shards_or_resume_and_the_ground_truth() {
    let (a, b, direct) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    run_with_threads(&path_config(a.path(), 2), 1).unwrap();
    for i in [1, 0] {
        let mut cfg = path_config(b.path(), 2);
        cfg.shard = (i, 2);
        run_with_threads(&cfg, 2).unwrap();
    }
    assert_same_files(a.path(), b.path());

    // A frame lost to a kill is rendered again to the same bytes.
    let s1 = b.path().join("train_pbr/000001");
    std::fs::remove_file(s1.join("rgb/000001.png")).unwrap();
    std::fs::remove_file(s1.join("rgb_linear/000001.exr")).unwrap();
    let mut cfg = path_config(b.path(), 2);
    cfg.resume = true;
    assert_eq!(run_job(&cfg).unwrap().frames_rendered, 1);
    assert_same_files(a.path(), b.path());

    // The ground truth does not depend on the integrator: only the pictures and the recorded
    // settings differ from a direct run of the same preset.
    let mut cfg = path_config(direct.path(), 2);
    cfg.preset.render.integrator = scenes::preset::Integrator::Direct;
    run_job(&cfg).unwrap();
    let (fa, fd) = (files(a.path()), files(direct.path()));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fd.keys().collect::<Vec<_>>());
    let mut pictures = 0;
    for (k, v) in &fa {
        let top = k.iter().nth(2).and_then(|c| c.to_str()).unwrap_or("");
        if top == "rgb" || top == "rgb_linear" || k.ends_with("pam_render.json") {
            pictures += usize::from(v != &fd[k]);
        } else {
            assert!(
                v == &fd[k],
                "{} differs between the integrators",
                k.display()
            );
        }
    }
    assert!(pictures >= 8, "only {pictures} pictures differ");

    // The linear EXR is the sRGB image before tone mapping (the preset's sensor is clean).
    let linear = scenes::bop::read_rgb_linear_exr(&s1.join("rgb_linear/000000.exr")).unwrap();
    let rgb = image::open(s1.join("rgb/000000.png")).unwrap().to_rgb8();
    let pixels: Vec<glam::Vec3> = linear
        .pixels()
        .map(|p| glam::Vec3::from_array(p.0))
        .collect();
    let mean = pixels.iter().sum::<glam::Vec3>() / pixels.len() as f32;
    assert!(mean.min_element() > 0.01, "a black picture: mean {mean}");
    assert_eq!(
        pam_render::shade::to_srgb8(&pixels, linear.width(), linear.height()),
        rgb
    );
}
