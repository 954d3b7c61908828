//! Helpers of the segmentation tests: the lock on burn's global generator, hand-made frames
//! and a tiny rendered dataset.

use std::path::Path;

use image::{GrayImage, ImageBuffer, Luma, Rgb, RgbImage};
use pam_render::job::{JobConfig, run_job};
use scenes::preset::Preset;
use scenes::{AnnotatedFrame, AnnotatedObject, Intrinsics, Pose};

pub use pam_infer::device_rng::lock as lock_device_rng;

/// A mask of `w x h` with 255 inside the half-open box `[x0, x1) x [y0, y1)`.
pub fn box_mask(w: u32, h: u32, [x0, y0, x1, y1]: [u32; 4]) -> GrayImage {
    GrayImage::from_fn(w, h, |u, v| {
        Luma([if (x0..x1).contains(&u) && (y0..y1).contains(&v) {
            255
        } else {
            0
        }])
    })
}

/// A frame of size `w x h` with the given RGB and instances `(obj_id, mask)`.
pub fn frame(rgb: RgbImage, objects: Vec<(u32, GrayImage)>) -> AnnotatedFrame {
    let (w, h) = rgb.dimensions();
    AnnotatedFrame {
        source: "hand-made".into(),
        rgb,
        depth_mm: ImageBuffer::from_pixel(w, h, Luma([500.0f32])),
        intrinsics: Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: f64::from(w) / 2.0,
            cy: f64::from(h) / 2.0,
            width: w,
            height: h,
        },
        objects: objects
            .into_iter()
            .map(|(obj_id, mask_visib)| AnnotatedObject {
                obj_id,
                pose: Pose::default(),
                mask_visib,
                bbox_xywh: None,
            })
            .collect(),
    }
}

/// A grey `w x h` image.
pub fn grey(w: u32, h: u32) -> RgbImage {
    RgbImage::from_pixel(w, h, Rgb([128, 128, 128]))
}

/// Renders `scenes` scenes of two views each at 80x60 (width x height) with the built-in
/// objects into `root` (BOP layout: `root/train_pbr`, `root/models`); returns the object ids
/// of the catalogue.
pub fn render_tiny(root: &Path, scenes: u32, seed: u64) -> Vec<u32> {
    let mut preset = Preset::builtin("builtin").unwrap();
    preset.render.image_size_px = Some([80, 60]);
    preset.render.samples_per_pixel = 1;
    preset.camera.views_per_scene = 2;
    let job = JobConfig {
        preset,
        models_dir: None,
        points_dir: None,
        out: root.to_path_buf(),
        split: "train_pbr".into(),
        scenes,
        seed,
        shard: (0, 1),
        resume: false,
        progress: false,
    };
    run_job(&job).unwrap();
    let catalogue = scenes::Catalogue::load(
        &root.join("models"),
        &scenes::catalogue::CatalogueOptions::default(),
    )
    .unwrap();
    catalogue.iter().map(|m| m.id).collect()
}
