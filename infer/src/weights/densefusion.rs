//! DenseFusion's own PyTorch checkpoints (`pose_model_*.pth`, `pose_refine_model_*.pth`), in
//! both the zip container (PyTorch >= 1.6) and the legacy pickle stream the authors released
//! theirs in. Read with `pytorch-reader`; names and layouts are translated to ours:
//!
//! | DenseFusion | here |
//! |---|---|
//! | `cnn.model.module.feats.…`, `….downsample.0.weight` | `cnn.feats.…`, `….downsample.weight` |
//! | `cnn.model.module.psp.stages.i.1.weight` | `cnn.psp.stages.i.weight` |
//! | `cnn.model.module.up_k.conv.1.*`, `up_k.conv.2.weight` (PReLU) | `cnn.up_k.conv.*`, `cnn.up_k.act.alpha` |
//! | `cnn.model.module.final.0.*`, `classifier.{0,2}.*` | `cnn.final_conv.*`, `cnn.classifier.{fc1,fc2}.*` |
//! | `feat.convX.weight` `[out, in, 1]` | `feat.convX.weight` `[out, in]` |
//! | estimator `convK_{r,t,c}.weight` `[out, in, 1]` | `head_{r,t,c}.convK.weight` `[out, in]` |
//! | refiner `convK_{r,t}.weight` (Linear `[out, in]`) | `head_{r,t}.fcK.weight` `[in, out]` |

use std::collections::BTreeMap;
use std::path::Path;

use pytorch_reader::{DType, PytorchReader};

use super::named::{self, HostTensor};
use crate::error::{InferError, Result};
use crate::model::{PoseNet, PoseNetConfig, PoseRefineNet, PoseRefineNetConfig};

/// Which network a checkpoint holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckpointKind {
    Estimator,
    Refiner,
}

/// A DenseFusion checkpoint's tensors under DenseFusion's names.
#[derive(Debug)]
pub struct DenseFusionCheckpoint {
    pub tensors: BTreeMap<String, HostTensor>,
}

fn weights_error(path: &Path, message: impl Into<String>) -> InferError {
    InferError::Weights {
        file: path.to_path_buf(),
        message: message.into(),
    }
}

fn to_f32(path: &Path, name: &str, dtype: DType, bytes: &[u8]) -> Result<Vec<f32>> {
    let values = match dtype {
        DType::F32 => bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        DType::F64 => bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunk")) as f32)
            .collect(),
        other => {
            return Err(weights_error(
                path,
                format!("tensor `{name}` has dtype {other:?}; expected float32 or float64"),
            ));
        }
    };
    Ok(values)
}

impl DenseFusionCheckpoint {
    /// Reads every tensor of a `.pth` state dict (either container).
    pub fn read(path: &Path) -> Result<Self> {
        let reader = PytorchReader::new(path).map_err(|err| {
            weights_error(path, format!("not a readable PyTorch checkpoint: {err}"))
        })?;
        let mut tensors = BTreeMap::new();
        for (name, tensor) in reader.into_tensors() {
            // `num_batches_tracked` (BatchNorm counters) carry no weights.
            if name.ends_with("num_batches_tracked") {
                continue;
            }
            let bytes = tensor
                .read()
                .map_err(|err| weights_error(path, err.to_string()))?;
            let data = to_f32(path, &name, tensor.dtype(), &bytes)?;
            let shape = tensor.shape().to_vec();
            let host = HostTensor::new(shape, data).ok_or_else(|| {
                weights_error(path, format!("tensor `{name}`: data and shape disagree"))
            })?;
            // A model saved while wrapped in DataParallel has every key under `module.`.
            let name = name.strip_prefix("module.").unwrap_or(&name).to_string();
            tensors.insert(name, host);
        }
        Ok(DenseFusionCheckpoint { tensors })
    }

    /// The network this checkpoint holds, from its keys.
    pub fn kind(&self, path: &Path) -> Result<CheckpointKind> {
        if self.tensors.keys().any(|k| k.starts_with("cnn.")) {
            Ok(CheckpointKind::Estimator)
        } else if self.tensors.contains_key("conv1_r.weight")
            && self.tensors.contains_key("feat.conv1.weight")
        {
            Ok(CheckpointKind::Refiner)
        } else {
            Err(weights_error(
                path,
                "neither a DenseFusion PoseNet (keys `cnn.*`) nor a PoseRefineNet (keys `feat.*`, `conv1_r.*`)",
            ))
        }
    }

    /// The number of object classes K of the heads (`conv4_c` has K outputs; the refiner's
    /// `conv3_t` has 3 K).
    pub fn num_objects(&self, path: &Path) -> Result<usize> {
        match self.kind(path)? {
            CheckpointKind::Estimator => self.dim0(path, "conv4_c.weight", 1),
            CheckpointKind::Refiner => self.dim0(path, "conv3_t.weight", 3),
        }
    }

    fn dim0(&self, path: &Path, key: &str, per: usize) -> Result<usize> {
        let tensor = self
            .tensors
            .get(key)
            .ok_or_else(|| weights_error(path, format!("tensor `{key}` is missing")))?;
        Ok(tensor.shape[0] / per)
    }

    /// The tensors under our names and layouts.
    pub fn translated(self, kind: CheckpointKind) -> BTreeMap<String, HostTensor> {
        self.tensors
            .into_iter()
            .map(|(name, tensor)| translate(&name, tensor, kind))
            .collect()
    }
}

/// DenseFusion name and tensor -> ours (unknown names pass through and are reported as unused).
fn translate(name: &str, tensor: HostTensor, kind: CheckpointKind) -> (String, HostTensor) {
    let conv1d = |t: HostTensor| match t.shape.as_slice() {
        [out, inp, 1] => {
            let shape = vec![*out, *inp];
            t.reshaped(shape)
        }
        _ => t,
    };
    let linear = |t: HostTensor| {
        if t.shape.len() == 2 {
            t.transposed()
        } else {
            t
        }
    };
    if let Some(rest) = name.strip_prefix("cnn.model.module.") {
        let rest = rest.replace(".downsample.0.", ".downsample.");
        let mapped = if let Some(stage) = rest.strip_prefix("psp.stages.") {
            format!("psp.stages.{}", stage.replacen(".1.", ".", 1))
        } else if let Some((up, tail)) = rest.split_once(".conv.") {
            match tail {
                "2.weight" => format!("{up}.act.alpha"),
                _ => format!("{up}.conv.{}", tail.trim_start_matches("1.")),
            }
        } else if let Some(tail) = rest.strip_prefix("final.0.") {
            format!("final_conv.{tail}")
        } else if let Some(tail) = rest.strip_prefix("classifier.") {
            let tail = tail.replacen("0.", "fc1.", 1).replacen("2.", "fc2.", 1);
            return (format!("cnn.classifier.{tail}"), linear(tensor));
        } else {
            rest
        };
        return (format!("cnn.{mapped}"), tensor);
    }
    if name.starts_with("feat.") {
        return (name.to_string(), conv1d(tensor));
    }
    // Heads: convK_x.{weight,bias}.
    if let Some((layer, param)) = name.split_once('.')
        && let Some((conv, branch)) = layer.split_once('_')
        && let Some(k) = conv.strip_prefix("conv")
    {
        return match kind {
            CheckpointKind::Estimator => (format!("head_{branch}.conv{k}.{param}"), conv1d(tensor)),
            CheckpointKind::Refiner => (format!("head_{branch}.fc{k}.{param}"), linear(tensor)),
        };
    }
    (name.to_string(), tensor)
}

fn expect_kind(ckpt: &DenseFusionCheckpoint, path: &Path, want: CheckpointKind) -> Result<()> {
    let kind = ckpt.kind(path)?;
    if kind != want {
        return Err(weights_error(
            path,
            format!("holds a DenseFusion {kind:?}, but a {want:?} was asked for"),
        ));
    }
    Ok(())
}

/// Loads a checkpoint already read into `module`, after checking it holds a `want` network.
fn load_into<M: burn::module::Module>(
    ckpt: DenseFusionCheckpoint,
    path: &Path,
    want: CheckpointKind,
    module: M,
) -> Result<M> {
    expect_kind(&ckpt, path, want)?;
    let mut tensors = ckpt.translated(want);
    named::load(module, &mut tensors, path, |_| false)
}

/// Loads a DenseFusion `pose_model*.pth` into an estimator built from `config` (which must be
/// the base DenseFusion configuration with the checkpoint's K).
pub fn load_estimator(
    config: &PoseNetConfig,
    path: &Path,
    device: &burn::prelude::Device,
) -> Result<PoseNet> {
    let ckpt = DenseFusionCheckpoint::read(path)?;
    load_into(ckpt, path, CheckpointKind::Estimator, config.init(device))
}

/// Loads a DenseFusion `pose_refine_model*.pth` into a refiner built from `config`.
pub fn load_refiner(
    config: &PoseRefineNetConfig,
    path: &Path,
    device: &burn::prelude::Device,
) -> Result<PoseRefineNet> {
    let ckpt = DenseFusionCheckpoint::read(path)?;
    load_into(ckpt, path, CheckpointKind::Refiner, config.init(device))
}

/// A weights folder's content from DenseFusion checkpoints: the base configuration with the
/// checkpoint's K, DenseFusion's class list and symmetric objects for `dataset`, its point
/// count (500 for LineMod, 1000 for YCB-Video) and camera.
pub fn import(
    estimator: &Path,
    refiner: Option<&Path>,
    dataset: scenes::catalogue::Dataset,
    device: &burn::prelude::Device,
) -> Result<super::Weights> {
    use scenes::catalogue::Dataset;
    let objects = super::card::densefusion_objects(dataset);
    let ckpt = DenseFusionCheckpoint::read(estimator)?;
    let k = ckpt.num_objects(estimator)?;
    if k != objects.len() {
        return Err(weights_error(
            estimator,
            format!(
                "the heads have K = {k} classes, but DenseFusion's {dataset:?} list has {}",
                objects.len()
            ),
        ));
    }
    let (num_points, camera, iterations) = match dataset {
        Dataset::LineMod => (500, scenes::Intrinsics::LINEMOD, 4),
        Dataset::YcbVideo => (1000, scenes::Intrinsics::YCBV_CAMERA_1, 2),
    };
    let config = PoseNetConfig::densefusion(num_points, k);
    // The checkpoint was read once above (for K); load from it rather than reading it again.
    let est = load_into(
        ckpt,
        estimator,
        CheckpointKind::Estimator,
        config.init(device),
    )?;
    let (refiner_config, refiner_net) = match refiner {
        Some(path) => {
            let rc = PoseRefineNetConfig::new(num_points, k);
            let net = load_refiner(&rc, path, device)?;
            (Some(rc), Some(net))
        }
        None => (None, None),
    };
    // File names only: the card travels with the weights, the user's folders do not.
    let name = |p: &Path| {
        p.file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    };
    let mut inputs = vec![name(estimator)];
    inputs.extend(refiner.map(name));
    let mut card = super::ModelCard::new(
        config,
        refiner_config,
        objects,
        super::Provenance {
            source: "densefusion-checkpoint".into(),
            inputs,
            training: Default::default(),
            written_by: format!("pam-infer {}", env!("CARGO_PKG_VERSION")),
        },
    );
    card.camera = Some(camera);
    card.refine_iterations = iterations;
    Ok(super::Weights {
        card,
        estimator: est,
        refiner: refiner_net,
        segmentation: None,
    })
}
