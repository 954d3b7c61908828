//! End-to-end tests of the pam workspace live in `tests/tests/`; this library holds the helpers
//! they share (locating `../shared`, rendering small datasets, mutating files).

use std::path::PathBuf;

pub mod browser;

/// The shared data folder: `$PAM_SHARED` if set, else `../shared` beside the workspace root.
pub fn shared_dir() -> PathBuf {
    if let Ok(p) = std::env::var("PAM_SHARED") {
        return PathBuf::from(p);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared")
}

/// `shared/<sub>`, or `None` (the test skips, saying so) when it is missing; under `CI=true`
/// missing data panics instead. `PAM_MESHES` overrides `shared/meshes`.
pub fn shared(sub: &str) -> Option<PathBuf> {
    let path = match (sub.strip_prefix("meshes"), std::env::var_os("PAM_MESHES")) {
        (Some(rest), Some(m)) => PathBuf::from(m).join(rest.trim_start_matches('/')),
        _ => shared_dir().join(sub),
    };
    if path.exists() {
        return Some(path);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("shared data {sub} is missing (looked at {path:?}); set PAM_SHARED or PAM_MESHES");
    }
    eprintln!("skipping: shared data {sub} not found (set PAM_SHARED or PAM_MESHES)");
    None
}

/// Renders `scenes` scenes of `views` views of the built-in objects at `size` pixels and one
/// sample per pixel into the dataset folder `dir` (split `train_pbr`), from `seed`.
pub fn render_builtin(dir: &std::path::Path, size: [u32; 2], scenes: u32, views: u32, seed: u64) {
    let mut preset = scenes::preset::Preset::builtin("builtin").expect("shipped preset");
    preset.render.image_size_px = Some(size);
    preset.render.samples_per_pixel = 1;
    preset.camera.views_per_scene = views;
    pam_render::job::run_job(&pam_render::job::JobConfig {
        preset,
        models_dir: None,
        points_dir: None,
        out: dir.to_path_buf(),
        split: "train_pbr".into(),
        scenes,
        seed,
        shard: (0, 1),
        resume: false,
        progress: false,
    })
    .expect("the built-in preset renders");
}

pub mod fuzz;
