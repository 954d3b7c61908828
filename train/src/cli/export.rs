//! `pam-train export`: a dataset in YCB-Video's or Linemod_preprocessed's own layout (or a
//! BOP split) rewritten as a BOP split with its models, for `pam-infer run` / `eval` and
//! bop_toolkit; this is how real frames are scored with models trained on rendered ones.

use std::path::PathBuf;

use pam_train::Result;
use pam_train::bop_export::export_bop;
use scenes::real::MaskSource;

use super::pose::{DataFormat, FileSource, load_models, open_file_source};

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// What --data holds: ycbv, linemod or bop.
    #[arg(long, value_enum)]
    pub format: DataFormat,
    /// The dataset root (YCB-Video, Linemod_preprocessed) or BOP split folder.
    #[arg(long)]
    pub data: PathBuf,
    /// The frame list: a YCB-Video image_sets name (keyframe, train, ...) or Linemod's
    /// train/test list.
    #[arg(long, default_value = "keyframe")]
    pub list: String,
    /// The models the poses refer to (YCB-Video's are aligned with these meshes); also
    /// written into OUT/models.
    #[arg(long)]
    pub models: PathBuf,
    /// Linemod objects to read, by number (YCB-Video frames name their own).
    #[arg(long, value_delimiter = ',')]
    pub objects: Vec<u32>,
    /// Linemod: the SegNet masks instead of the ground truth.
    #[arg(long)]
    pub segnet: bool,
    /// The BOP dataset root to write (camera.json, models/, the split folder).
    #[arg(long)]
    pub out: PathBuf,
    /// The split folder name.
    #[arg(long, default_value = "test")]
    pub split: String,
}

pub fn run(args: ExportArgs) -> Result<()> {
    let (catalogue, _) = load_models(&args.data, Some(&args.models))?;
    let source = open_file_source(
        &FileSource {
            format: args.format,
            path: &args.data,
            list: &args.list,
            objects: &args.objects,
            mask: if args.segnet {
                MaskSource::SegNet
            } else {
                MaskSource::GroundTruth
            },
        },
        &catalogue,
        &mut None,
    )?;
    let summary = export_bop(
        source.as_ref(),
        &args.out,
        &args.split,
        Some(&catalogue),
        true,
    )?;
    println!(
        "exported {} frames ({} instances) into {}; {} were already there",
        summary.written,
        summary.instances,
        summary.split_dir.display(),
        summary.kept
    );
    Ok(())
}
