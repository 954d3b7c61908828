//! BOP dataset I/O: a writer and a reader for BOP splits, exactly as bop_toolkit reads them
//! (`bop_toolkit_lib/inout.py`, `dataset_params.py`, `docs/bop_datasets_format.md`).
//!
//! - [`layout`]: folder and file names (`{scene:06}/rgb/{im:06}.png`, masks, JSON files).
//! - [`camera`]: `camera.json` ([`DatasetCamera`]) and `scene_camera.json` ([`CameraEntry`]).
//! - [`gt`]: `scene_gt.json` ([`GtEntry`]: `obj_id` and the model-to-camera [`Pose`], mm).
//! - [`gt_info`]: `scene_gt_info.json` ([`GtInfo`]) and the helpers that compute it.
//! - [`images`]: RGB (PNG/JPEG), 16-bit depth PNG (mm on our side), 0/255 masks.
//! - [`writer`]: [`SplitWriter`], frame by frame and resumable after a kill.
//! - [`reader`]: [`BopDataset`], [`BopSplit`], [`BopScene`].
//! - [`results`]: the results CSV of pose estimates ([`PoseEstimate`]) that bop_toolkit evaluates.
//!
//! JSON is written in bop_toolkit's `save_json` layout, one line per image, with floats in
//! shortest round-trip form, so poses read back bit-exactly. The models folder
//! (`models_info.json`, PLY files) belongs to [`crate::catalogue`].
//!
//! [`Pose`]: crate::geometry::Pose

pub mod camera;
pub mod exr_depth;
pub mod exr_file;
pub mod exr_rgb;
pub mod gt;
pub mod gt_info;
pub mod images;
mod json;
pub mod layout;
pub mod reader;
pub mod results;
pub mod writer;

pub use camera::{CameraEntry, DatasetCamera, read_scene_camera, scene_camera_to_json};
pub use exr_depth::{read_depth_exr, write_depth_exr};
pub use exr_rgb::{read_rgb_linear_exr, write_rgb_linear_exr};
pub use gt::{GtEntry, read_scene_gt, scene_gt_to_json};
pub use gt_info::{GtInfo, bbox_xywh, read_scene_gt_info, scene_gt_info_to_json, visib_fract};
pub use images::{DepthMm, RgbFormat};
pub use reader::{BopDataset, BopScene, BopSplit};
pub use results::{PoseEstimate, read_results, write_results};
pub use writer::{FrameAnnotations, FrameImages, SplitWriter, WriterOptions};
