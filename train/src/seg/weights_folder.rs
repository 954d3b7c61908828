//! The trained segmentation network as it leaves a run: the run's `best/` folder
//! (`segmentation.safetensors` and `segmentation.json`, what pam-infer needs besides the card),
//! and [`export_into`], which merges it into an existing pam-infer weights folder.
//!
//! `best/` is not a weights folder by itself (it has no pose network); it holds exactly the
//! tensors and the description that a weights folder's `segmentation.safetensors` and
//! `card.segmentation` take.

use std::path::Path;

use burn::prelude::*;
use pam_infer::model::segnet::{SegNet, SegNetConfig};
use pam_infer::weights::ModelCard;
use pam_infer::weights::native::{CARD_FILE, SEGMENTATION_FILE, load_module, save_module};
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};

/// The description next to the tensors in `best/`.
pub const SEG_EXPORT_FILE: &str = "segmentation.json";
/// The format [`SegExport`] is written in.
pub const SEG_EXPORT_FORMAT: &str = "pam-segmentation/1";

/// `segmentation.json`: which network the tensors are, for which objects, and how good.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegExport {
    pub format: String,
    pub segnet: SegNetConfig,
    /// BOP object ids in class order: label `k + 1` is `objects[k]`, 0 the background.
    pub objects: Vec<u32>,
    /// The epoch the tensors are from.
    pub epoch: usize,
    /// Mean validation cross-entropy per pixel (nats) of that epoch.
    pub val_ce: f64,
    /// Mean validation IoU of that epoch, background included, when any class had one.
    pub val_mean_iou: Option<f64>,
    /// The factor frames were resized by in training, and so `segnet.input_scale`.
    pub image_scale: f64,
    /// The run's seed.
    pub seed: u64,
    /// The pam version that wrote it.
    pub written_by: String,
}

/// Writes `model`'s tensors and `export` into `dir` (created if needed), each file atomically.
pub fn write_export(dir: &Path, model: &SegNet, export: &SegExport) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| scenes::Error::io(dir, e))?;
    save_module(&model.valid(), &dir.join(SEGMENTATION_FILE))?;
    let json = serde_json::to_vec_pretty(export).expect("the export serialises");
    scenes::io::write_atomic(&dir.join(SEG_EXPORT_FILE), &json)?;
    Ok(())
}

/// Reads and checks `dir/segmentation.json`.
pub fn read_export(dir: &Path) -> Result<SegExport> {
    let path = dir.join(SEG_EXPORT_FILE);
    // An export written before the SegNet had an input scale was trained at `image_scale`.
    let export: SegExport = scenes::io::read_json_upgraded(&path, |v| {
        let trained_at = v.get("image_scale").cloned();
        if let Some(segnet) = v.get_mut("segnet") {
            SegNetConfig::upgrade_json_trained_at(segnet, trained_at);
        }
    })?;
    if export.format != SEG_EXPORT_FORMAT {
        return Err(TrainError::Config {
            file: path,
            field: "format".into(),
            message: format!(
                "`{}`: this build reads `{SEG_EXPORT_FORMAT}`",
                export.format
            ),
        });
    }
    if export.segnet.num_classes != export.objects.len() + 1 {
        return Err(TrainError::Config {
            file: path,
            field: "segnet.num_classes".into(),
            message: format!(
                "{}: expected the {} objects plus the background",
                export.segnet.num_classes,
                export.objects.len()
            ),
        });
    }
    if let Err(message) = export.segnet.validate() {
        return Err(TrainError::Config {
            file: path,
            field: "segnet".into(),
            message,
        });
    }
    Ok(export)
}

/// Adds the segmentation network of `export_dir` (a run's `best/`) to the pam-infer weights
/// folder `weights_dir`: its `segmentation.safetensors`, and `card.segmentation` in its
/// existing `card.json`. The card's classes must be the segmentation's objects in the same
/// order. The tensors are checked against the config before anything is written; the tensors
/// are written first and the card last, each atomically, so the folder is never left with a
/// card naming tensors it does not have.
pub fn export_into(export_dir: &Path, weights_dir: &Path) -> Result<()> {
    let export = read_export(export_dir)?;
    let card_path = weights_dir.join(CARD_FILE);
    let mut card = ModelCard::load(&card_path)?;
    let card_ids: Vec<u32> = card.objects.iter().map(|o| o.obj_id).collect();
    if card_ids != export.objects {
        return Err(TrainError::Config {
            file: card_path,
            field: "objects".into(),
            message: format!(
                "classes are objects {card_ids:?}, but the segmentation in {} was trained for \
                 {:?} (class order matters)",
                export_dir.display(),
                export.objects
            ),
        });
    }
    let tensors = export_dir.join(SEGMENTATION_FILE);
    load_module(
        export.segnet.init(&Device::default().without_autodiff()),
        &tensors,
    )?;
    let bytes = scenes::io::read_bytes(&tensors)?;
    scenes::io::write_atomic(&weights_dir.join(SEGMENTATION_FILE), &bytes)?;
    card.segmentation = Some(export.segnet.clone());
    card.provenance.training.insert(
        "segmentation".into(),
        serde_json::json!({
            "source": "pam-train seg",
            "epoch": export.epoch,
            "val_ce": export.val_ce,
            "val_mean_iou": export.val_mean_iou,
            "image_scale": export.image_scale,
            "seed": export.seed,
        }),
    );
    card.validate(&card_path)?;
    let json = serde_json::to_vec_pretty(&card).expect("the card serialises");
    scenes::io::write_atomic(&card_path, &json)?;
    Ok(())
}
