//! Writes any [`FrameSource`] (YCB-Video's or Linemod_preprocessed's own layout, rendered
//! frames) as a BOP split, so that `pam-infer run` and `eval`, and bop_toolkit, work on it
//! unchanged: this is how real frames are scored with models trained on rendered ones
//! (sim-to-real).
//!
//! The real layouts carry visible masks only, so `mask/` holds the visible mask too and
//! `scene_gt_info.json` counts the visible silhouette as the whole one (visib_fract 1). Poses
//! are written as the source gives them: for YCB-Video, already moved into the meshes' frame
//! by the source's offsets. Frame `i` of the source is image `i` of scene 0; finished frames
//! are kept when an export is run again.

use std::path::{Path, PathBuf};

use image::GrayImage;
use scenes::bop::camera::{CameraEntry, DatasetCamera};
use scenes::bop::gt::GtEntry;
use scenes::bop::gt_info::GtInfo;
use scenes::bop::images::RgbFormat;
use scenes::bop::writer::{FrameAnnotations, FrameImages, SplitWriter, WriterOptions};
use scenes::catalogue::Catalogue;

use crate::data::FrameSource;
use crate::error::{Result, TrainError};

/// Depth units of the written depth PNGs: 0.1 mm, as BOP's YCB-Video.
pub const EXPORT_DEPTH_SCALE: f64 = 0.1;

/// What [`export_bop`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSummary {
    pub split_dir: PathBuf,
    /// Frames written now.
    pub written: usize,
    /// Frames already complete from an earlier run.
    pub kept: usize,
    /// Annotated instances in the frames written now.
    pub instances: usize,
}

/// Writes `source` into `root/split` (with `root/camera.json`, and `root/models` from
/// `catalogue` when given). RGB is written as PNG: real frames are not recompressed.
pub fn export_bop(
    source: &dyn FrameSource,
    root: &Path,
    split: &str,
    catalogue: Option<&Catalogue>,
    progress: bool,
) -> Result<ExportSummary> {
    if source.is_empty() {
        return Err(TrainError::Invalid(format!(
            "{}: no frames to export",
            source.name()
        )));
    }
    let first = source.frame(0)?;
    let camera = DatasetCamera::from_intrinsics(&first.intrinsics, EXPORT_DEPTH_SCALE);
    let options = WriterOptions {
        rgb: RgbFormat::Png,
        ..WriterOptions::default()
    };
    let mut writer = SplitWriter::create(root, split, camera, options)?;
    if let Some(catalogue) = catalogue {
        catalogue.save_bop_models(&root.join("models"))?;
    }
    let done = writer.begin_scene(0)?;
    let bar = crate::progress::bar(source.len() as u64, progress, "exporting frames");
    let (mut written, mut instances) = (0, 0);
    for i in 0..source.len() {
        bar.inc(1);
        let im_id = u32::try_from(i)
            .map_err(|_| TrainError::Invalid(format!("{}: too many frames", source.name())))?;
        if done.contains(&im_id) {
            continue;
        }
        let frame = if i == 0 {
            first.clone()
        } else {
            source.frame(i)?
        };
        frame.validate()?;
        let masks: Vec<GrayImage> = frame.objects.iter().map(|o| o.mask_visib.clone()).collect();
        let gt = frame
            .objects
            .iter()
            .map(|o| GtEntry {
                obj_id: o.obj_id,
                pose: o.pose,
            })
            .collect();
        let gt_info = masks
            .iter()
            .map(|m| GtInfo::compute(m, (0, 0), m, &frame.depth_mm))
            .collect::<scenes::Result<Vec<_>>>()?;
        writer.write_frame(
            0,
            im_id,
            &FrameImages {
                rgb: &frame.rgb,
                rgb_linear: None,
                depth_mm: Some(&frame.depth_mm),
                masks: &masks,
                masks_visib: &masks,
            },
            FrameAnnotations {
                camera: CameraEntry::new(&frame.intrinsics, EXPORT_DEPTH_SCALE),
                gt,
                gt_info,
            },
        )?;
        written += 1;
        instances += masks.len();
    }
    bar.finish_and_clear();
    let split_dir = writer.split_dir().to_path_buf();
    writer.finish()?;
    Ok(ExportSummary {
        split_dir,
        written,
        kept: done.len(),
        instances,
    })
}
