//! File and folder names of a BOP split (bop_toolkit `dataset_params.get_split_params`).
//!
//! ```text
//! DATASET/camera.json
//! DATASET/SPLIT/{scene_id:06}/scene_camera.json, scene_gt.json, scene_gt_info.json
//!                            rgb/{im_id:06}.png|jpg   depth/{im_id:06}.png
//!                            mask/{im_id:06}_{gt_id:06}.png   mask_visib/{im_id:06}_{gt_id:06}.png
//! ```

use std::path::{Path, PathBuf};

/// The dataset-level camera file, at the dataset root.
pub const CAMERA_JSON: &str = "camera.json";
/// Per-image camera parameters of a scene.
pub const SCENE_CAMERA_JSON: &str = "scene_camera.json";
/// Per-image object poses of a scene.
pub const SCENE_GT_JSON: &str = "scene_gt.json";
/// Per-image visibility statistics and boxes of a scene.
pub const SCENE_GT_INFO_JSON: &str = "scene_gt_info.json";

/// `SPLIT/{scene_id:06}`.
pub fn scene_dir(split_dir: &Path, scene_id: u32) -> PathBuf {
    split_dir.join(format!("{scene_id:06}"))
}

/// `rgb/{im_id:06}.{ext}` in a scene folder; `ext` is `png` or `jpg`.
pub fn rgb_path(scene_dir: &Path, im_id: u32, ext: &str) -> PathBuf {
    scene_dir.join("rgb").join(format!("{im_id:06}.{ext}"))
}

/// `depth/{im_id:06}.png` in a scene folder.
pub fn depth_path(scene_dir: &Path, im_id: u32) -> PathBuf {
    scene_dir.join("depth").join(format!("{im_id:06}.png"))
}

/// `depth_exr/{im_id:06}.exr` in a scene folder: exact float depth in mm (pam's extension).
pub fn depth_exr_path(scene_dir: &Path, im_id: u32) -> PathBuf {
    scene_dir.join("depth_exr").join(format!("{im_id:06}.exr"))
}

/// `rgb_linear/{im_id:06}.exr` in a scene folder: linear RGB radiance (pam's extension).
pub fn rgb_linear_exr_path(scene_dir: &Path, im_id: u32) -> PathBuf {
    scene_dir.join("rgb_linear").join(format!("{im_id:06}.exr"))
}

/// `mask/{im_id:06}_{gt_id:06}.png`: the object's silhouette, ignoring occlusion.
pub fn mask_path(scene_dir: &Path, im_id: u32, gt_id: usize) -> PathBuf {
    scene_dir
        .join("mask")
        .join(format!("{im_id:06}_{gt_id:06}.png"))
}

/// `mask_visib/{im_id:06}_{gt_id:06}.png`: the visible part of the silhouette.
pub fn mask_visib_path(scene_dir: &Path, im_id: u32, gt_id: usize) -> PathBuf {
    scene_dir
        .join("mask_visib")
        .join(format!("{im_id:06}_{gt_id:06}.png"))
}

/// Parses a scene folder name: exactly six (or more) decimal digits.
pub(crate) fn parse_scene_dir_name(name: &str) -> Option<u32> {
    (name.len() >= 6 && name.bytes().all(|b| b.is_ascii_digit()))
        .then(|| name.parse().ok())
        .flatten()
}
