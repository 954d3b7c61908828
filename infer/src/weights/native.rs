//! The native weights folder: `card.json` plus one safetensors file per network
//! (`estimator.safetensors`, `refiner.safetensors`), tensors named by their module paths in f32.
//!
//! safetensors rather than a burn record: the file is readable from Python (`safetensors.torch`)
//! and every tensor is checked by name and shape on load, so a file for another configuration
//! fails with the tensor's name and both shapes. Files are written atomically and the card last,
//! so a folder with a card is complete.

use std::collections::BTreeMap;
use std::path::Path;

use burn::prelude::*;
use safetensors::SafeTensors;
use safetensors::tensor::{Dtype, TensorView};

use super::card::ModelCard;
use super::named::{self, HostTensor};
use crate::error::{InferError, Result};
use crate::model::segnet::SegNet;
use crate::model::{PoseNet, PoseRefineNet};

pub const CARD_FILE: &str = "card.json";
pub const ESTIMATOR_FILE: &str = "estimator.safetensors";
pub const REFINER_FILE: &str = "refiner.safetensors";
pub const SEGMENTATION_FILE: &str = "segmentation.safetensors";

/// Writes every float tensor of `module` to a safetensors file.
pub fn save_module<M: Module>(module: &M, path: &Path) -> Result<()> {
    let tensors = named::collect(module, true);
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .into_iter()
        .map(|(name, t)| {
            let raw = t.data.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name, t.shape, raw)
        })
        .collect();
    let views: Vec<(String, TensorView<'_>)> = bytes
        .iter()
        .map(|(name, shape, raw)| {
            let view =
                TensorView::new(Dtype::F32, shape.clone(), raw).expect("shape holds the data");
            (name.clone(), view)
        })
        .collect();
    let serialized = safetensors::serialize(views, None).map_err(|err| InferError::Weights {
        file: path.to_path_buf(),
        message: format!("cannot serialise: {err}"),
    })?;
    scenes::io::write_atomic(path, &serialized)?;
    Ok(())
}

/// Reads a safetensors file into host tensors (f32; f64 and f16 are converted).
pub fn read_safetensors(path: &Path) -> Result<BTreeMap<String, HostTensor>> {
    let bytes = scenes::io::read_bytes(path)?;
    let bad = |message: String| InferError::Weights {
        file: path.to_path_buf(),
        message,
    };
    let st = SafeTensors::deserialize(&bytes)
        .map_err(|err| bad(format!("not a safetensors file: {err}")))?;
    let mut out = BTreeMap::new();
    for (name, view) in st.tensors() {
        let data: Vec<f32> = match view.dtype() {
            Dtype::F32 => view
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
            Dtype::F64 => view
                .data()
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")) as f32)
                .collect(),
            other => {
                return Err(bad(format!(
                    "tensor `{name}` has dtype {other:?}; expected F32 or F64"
                )));
            }
        };
        let tensor = HostTensor::new(view.shape().to_vec(), data)
            .ok_or_else(|| bad(format!("tensor `{name}`: data and shape disagree")))?;
        out.insert(name, tensor);
    }
    Ok(out)
}

/// Loads a safetensors file written by [`save_module`] into `module`.
pub fn load_module<M: Module>(module: M, path: &Path) -> Result<M> {
    let mut tensors = read_safetensors(path)?;
    named::load(module, &mut tensors, path, |_| false)
}

/// A loaded weights folder.
#[derive(Debug)]
pub struct Weights {
    pub card: ModelCard,
    pub estimator: PoseNet,
    pub refiner: Option<PoseRefineNet>,
    pub segmentation: Option<SegNet>,
}

impl Weights {
    /// The factor frames are resized by for the segmentation network (its card's
    /// `input_scale`; 1 without a network).
    pub fn segmentation_scale(&self) -> f64 {
        self.card
            .segmentation
            .as_ref()
            .map_or(1.0, |c| c.input_scale)
    }

    /// Reads `dir/card.json` and the networks it names onto `device`.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        let card = ModelCard::load(&dir.join(CARD_FILE))?;
        let estimator = load_module(card.estimator.init(device), &dir.join(ESTIMATOR_FILE))?;
        let refiner = match &card.refiner {
            Some(config) => Some(load_module(config.init(device), &dir.join(REFINER_FILE))?),
            None => None,
        };
        let segmentation = match &card.segmentation {
            Some(config) => Some(load_module(
                config.init(device),
                &dir.join(SEGMENTATION_FILE),
            )?),
            None => None,
        };
        Ok(Weights {
            card,
            estimator,
            refiner,
            segmentation,
        })
    }

    /// Writes the folder (created if needed): tensors first, the card last.
    pub fn save(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| scenes::Error::io(dir, e))?;
        save_module(&self.estimator, &dir.join(ESTIMATOR_FILE))?;
        if let Some(refiner) = &self.refiner {
            save_module(refiner, &dir.join(REFINER_FILE))?;
        }
        if let Some(segmentation) = &self.segmentation {
            save_module(segmentation, &dir.join(SEGMENTATION_FILE))?;
        }
        let json = serde_json::to_vec_pretty(&self.card).expect("the card serialises");
        scenes::io::write_atomic(&dir.join(CARD_FILE), &json)?;
        Ok(())
    }
}

impl Weights {
    /// Freshly initialised networks for `card` (seeded): the starting point of training, and
    /// a stand-in for tests and benchmarks.
    pub fn random(card: ModelCard, seed: u64, device: &Device) -> Self {
        device.seed(seed);
        let estimator = card.estimator.init(device);
        let refiner = card.refiner.as_ref().map(|c| c.init(device));
        let segmentation = card.segmentation.as_ref().map(|c| c.init(device));
        Weights {
            card,
            estimator,
            refiner,
            segmentation,
        }
    }
}
