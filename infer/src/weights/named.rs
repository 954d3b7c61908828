//! Parameters by name: the dotted path of every float tensor of a module (`feat.conv1.weight`,
//! `cnn.feats.layer1.0.conv1.weight`), to read them out, count them, and replace them from a
//! file with shape checks that name the tensor.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::module::{ModuleMapper, ModuleVisitor, Param};
use burn::prelude::*;

use crate::error::{InferError, Result};

/// A tensor read from a file, as f32 in row-major order.
#[derive(Debug, Clone, PartialEq)]
pub struct HostTensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

impl HostTensor {
    /// A host tensor, checking that the shape holds the data.
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Option<Self> {
        (shape.iter().product::<usize>() == data.len()).then_some(HostTensor { shape, data })
    }

    /// The same values in another shape with as many elements.
    pub fn reshaped(self, shape: Vec<usize>) -> Self {
        debug_assert_eq!(shape.iter().product::<usize>(), self.data.len());
        HostTensor {
            shape,
            data: self.data,
        }
    }

    /// The transpose of a 2-D tensor.
    pub fn transposed(self) -> Self {
        let [rows, cols] = [self.shape[0], self.shape[1]];
        let mut data = vec![0.0; self.data.len()];
        for r in 0..rows {
            for c in 0..cols {
                data[c * rows + r] = self.data[r * cols + c];
            }
        }
        HostTensor {
            shape: vec![cols, rows],
            data,
        }
    }
}

/// Whether a parameter path names BatchNorm running statistics (state, not trained weights).
pub fn is_running_stat(path: &str) -> bool {
    path.ends_with("running_mean") || path.ends_with("running_var")
}

#[derive(Default)]
struct PathStack {
    stack: Vec<String>,
}

impl PathStack {
    fn enter(&mut self, name: &str) {
        self.stack.push(name.to_string());
    }
    fn exit(&mut self) {
        self.stack.pop();
    }
    fn joined(&self) -> String {
        self.stack.join(".")
    }
}

struct Collector {
    path: PathStack,
    read_values: bool,
    out: Vec<(String, HostTensor)>,
}

impl ModuleVisitor for Collector {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.enter(name);
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.exit();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        let shape = value.dims().to_vec();
        let data = if self.read_values {
            value
                .into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .expect("float parameters convert to f32")
        } else {
            Vec::new()
        };
        self.out
            .push((self.path.joined(), HostTensor { shape, data }));
    }
}

/// Every float tensor of `module` (parameters and running statistics) with its path and shape;
/// the values too when `read_values`.
pub fn collect<M: Module>(module: &M, read_values: bool) -> Vec<(String, HostTensor)> {
    let mut collector = Collector {
        path: PathStack::default(),
        read_values,
        out: Vec::new(),
    };
    module.visit(&mut collector);
    collector.out
}

/// `onto` (a module of the same configuration, on any device) with every float tensor of
/// `from`: the same weights and running statistics on another device or backend. The tensors
/// come back as plain values; on an autodiff device, `.train()` makes them parameters again.
pub fn copy_onto<M: Module>(from: &M, onto: M) -> Result<M> {
    let mut tensors: BTreeMap<String, HostTensor> = collect(from, true).into_iter().collect();
    load(
        onto,
        &mut tensors,
        Path::new("(a module in memory)"),
        |_| false,
    )
}

/// Trained parameters (BatchNorm running statistics excluded), as PyTorch's
/// `sum(p.numel() for p in model.parameters())` counts them.
pub fn trainable_params<M: Module>(module: &M) -> usize {
    collect(module, false)
        .iter()
        .filter(|(path, _)| !is_running_stat(path))
        .map(|(_, t)| t.shape.iter().product::<usize>())
        .sum()
}

struct Loader<'a> {
    path: PathStack,
    file: &'a Path,
    tensors: &'a mut BTreeMap<String, HostTensor>,
    device: Device,
    missing: Vec<String>,
    error: Option<InferError>,
}

impl ModuleMapper for Loader<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.enter(name);
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.exit();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        if self.error.is_some() {
            return param;
        }
        let name = self.path.joined();
        let Some(tensor) = self.tensors.remove(&name) else {
            self.missing.push(name);
            return param;
        };
        let expected = param.val().dims().to_vec();
        if tensor.shape != expected {
            self.error = Some(InferError::TensorShape {
                file: self.file.to_path_buf(),
                name,
                expected,
                found: tensor.shape,
            });
            return param;
        }
        let value = Tensor::<D>::from_data(TensorData::new(tensor.data, expected), &self.device);
        param.map(|_| value)
    }
}

/// Replaces every float tensor of `module` by the entry of the same path in `tensors`
/// (consumed). Fails on the first shape mismatch (naming the tensor and both shapes), on
/// missing tensors, and on tensors left over that `ignore` does not accept.
pub fn load<M: Module>(
    module: M,
    tensors: &mut BTreeMap<String, HostTensor>,
    file: &Path,
    ignore: impl Fn(&str) -> bool,
) -> Result<M> {
    let device = module.devices().into_iter().next().unwrap_or_default();
    let mut loader = Loader {
        path: PathStack::default(),
        file,
        tensors,
        device,
        missing: Vec::new(),
        error: None,
    };
    let module = module.map(&mut loader);
    if let Some(err) = loader.error {
        return Err(err);
    }
    let file: PathBuf = file.to_path_buf();
    if !loader.missing.is_empty() {
        return Err(InferError::Weights {
            file,
            message: format!(
                "{} tensor(s) the configured network needs are not in the file, e.g. {}",
                loader.missing.len(),
                loader
                    .missing
                    .iter()
                    .take(5)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    let unused: Vec<&String> = tensors.keys().filter(|k| !ignore(k)).collect();
    if !unused.is_empty() {
        return Err(InferError::Weights {
            file,
            message: format!(
                "{} tensor(s) in the file have no place in the configured network (another \
                 configuration?), e.g. {}",
                unused.len(),
                unused
                    .iter()
                    .take(5)
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    Ok(module)
}
