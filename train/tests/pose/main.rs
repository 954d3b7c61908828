//! Pose training end to end on tiny rendered data: the networks learn (one frame overfits
//! below 5 mm), a resumed run continues exactly where it stopped, and several seeds side by
//! side keep the one that validates best.

mod best_seed;
mod overfit;
mod resume;

use std::path::Path;

use pam_render::job::{JobConfig, run_job};
use scenes::preset::Preset;

/// Renders `scenes` scenes x `views` views of the built-in objects at 320x240 into `dir`.
pub fn render(dir: &Path, scenes: u32, views: u32, seed: u64) {
    let mut preset = Preset::builtin("builtin").unwrap();
    preset.render.image_size_px = Some([320, 240]);
    preset.render.samples_per_pixel = 1;
    preset.camera.views_per_scene = views;
    run_job(&JobConfig {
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
    .unwrap();
}
