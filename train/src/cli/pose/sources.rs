//! The frame sources of a run: a dataset on disk in one of the file formats, or frames
//! rendered while training, for training and for validation.

use std::path::Path;
use std::sync::Arc;

use pam_train::data::seeds::derive_seed;
use pam_train::data::{
    BopSource, FrameSource, LinemodFrames, LinemodSource, OnlineOptions, OnlineRenderSource,
    YcbvFrames, YcbvSource,
};
use pam_train::{Result, TrainError};
use scenes::Catalogue;
use scenes::real::{MaskSource, PoseFrame, YcbVideo};

use super::args::{DataFormat, PoseArgs, data_path};
use super::models::Models;

/// The training and validation sources, and the inputs the run records.
pub(super) struct Sources {
    pub(super) train: Arc<dyn FrameSource>,
    pub(super) val: Arc<dyn FrameSource>,
    pub(super) inputs: Vec<String>,
}

/// Tag of the online validation set's seed, apart from the training set's.
const ONLINE_VAL_TAG: u64 = 0x5641_4c53; // "VALS"

/// A dataset on disk in one of the file formats (not online).
pub struct FileSource<'a> {
    pub format: DataFormat,
    pub path: &'a Path,
    /// The frame list: YCB-Video's image_sets name or Linemod's train/test.
    pub list: &'a str,
    /// Linemod objects to read (YCB-Video and BOP frames carry their own).
    pub objects: &'a [u32],
    /// Linemod's masks: ground truth or SegNet's.
    pub mask: MaskSource,
}

/// Opens a dataset on disk. YCB-Video's poses are moved into the catalogue meshes' frame;
/// the offsets are found once and kept in `ycbv_frame` for the next YCB-Video source.
pub fn open_file_source(
    s: &FileSource,
    catalogue: &Catalogue,
    ycbv_frame: &mut Option<PoseFrame>,
) -> Result<Arc<dyn FrameSource>> {
    Ok(match s.format {
        DataFormat::Bop => Arc::new(BopSource::open(s.path)?),
        DataFormat::Ycbv => {
            let dataset = YcbVideo::open(s.path)?;
            let frame = match ycbv_frame {
                Some(f) => f.clone(),
                None => {
                    eprintln!(
                        "aligning YCB-Video's points.xyz with the {} catalogue meshes",
                        catalogue.len()
                    );
                    let f = PoseFrame::Mesh(YcbvSource::mesh_offsets(&dataset, catalogue)?);
                    *ycbv_frame = Some(f.clone());
                    f
                }
            };
            Arc::new(YcbvSource::new(
                dataset.with_pose_frame(frame),
                &YcbvFrames::parse(s.list),
            )?)
        }
        DataFormat::Linemod => Arc::new(LinemodSource::open(
            s.path,
            s.objects,
            &LinemodFrames::parse(s.list),
            s.mask,
        )?),
        DataFormat::Online => {
            return Err(TrainError::Invalid(
                "--format online: frames rendered while training have no files to open".into(),
            ));
        }
    })
}

pub(super) fn open_sources(
    args: &PoseArgs,
    models: Models,
    catalogue: &Catalogue,
    seed: u64,
) -> Result<Sources> {
    let val_format = match (args.val_format, args.format, &args.val) {
        (Some(f), _, _) => f,
        (None, DataFormat::Online, Some(_)) => DataFormat::Bop,
        (None, f, _) => f,
    };
    // YCB-Video's offsets are computed once for both splits.
    let mut ycbv_frame: Option<PoseFrame> = None;
    let mut open_files = |format: DataFormat, path: &Path, list: &str, val: bool| {
        let mask = if val && args.val_segnet {
            MaskSource::SegNet
        } else {
            MaskSource::GroundTruth
        };
        let opened = FileSource {
            format,
            path,
            list,
            objects: &args.objects,
            mask,
        };
        open_file_source(&opened, catalogue, &mut ycbv_frame)
    };
    let val_list = |format: DataFormat| {
        args.val_list.clone().unwrap_or_else(|| {
            match format {
                DataFormat::Ycbv => "keyframe",
                _ => "test",
            }
            .to_string()
        })
    };
    let (train, online, mut inputs) = match models {
        Models::Files { dir, .. } => {
            let data = data_path(args)?;
            let train = open_files(args.format, data, &args.train_list, false)?;
            let inputs = vec![data.display().to_string(), dir.display().to_string()];
            (train, None, inputs)
        }
        Models::Online { preset, models } => {
            let options = OnlineOptions {
                seed: args.render_seed.unwrap_or(seed),
                frames: args.frames,
                scale: args.render_scale,
                ..OnlineOptions::default()
            };
            let source = Arc::new(OnlineRenderSource::from_run_models(
                &preset, *models, options,
            )?);
            let mut inputs = vec![source.name().to_string()];
            inputs.extend(args.models.iter().map(|d| d.display().to_string()));
            (source.clone() as Arc<dyn FrameSource>, Some(source), inputs)
        }
    };
    let val: Arc<dyn FrameSource> = match (val_format, &args.val) {
        (DataFormat::Online, _) => {
            let Some(online) = &online else {
                return Err(TrainError::Invalid(
                    "--val-format online: only with --format online (the validation frames \
                     are rendered from the training preset)"
                        .into(),
                ));
            };
            let val_seed = derive_seed(online.options().seed, &[ONLINE_VAL_TAG]);
            Arc::new(online.reseeded(val_seed, args.val_frames))
        }
        (format, Some(path)) => open_files(format, path, &val_list(format), true)?,
        (format, None) => {
            return Err(TrainError::Invalid(format!(
                "--val: required with --val-format {} (only online validation needs no files)",
                format.name()
            )));
        }
    };
    inputs.insert(1, val.name().to_string());
    Ok(Sources { train, val, inputs })
}
