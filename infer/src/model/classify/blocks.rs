//! Layer + BatchNorm pairs shared by the classification networks, and the optional-PAM step.
//!
//! The activation is left to the caller: PointNet uses ReLU, DGCNN LeakyReLU(0.2).

use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;

use crate::model::layers::{Pointwise, PointwiseConfig};
use crate::model::pam::Pam;

/// A shared per-point layer (1x1 conv with bias, as matmul) and its BatchNorm over `[B, C, N]`.
#[derive(Module, Debug)]
pub struct PointBn {
    pub conv: Pointwise,
    pub bn: BatchNorm,
}

impl PointBn {
    pub fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        PointBn {
            conv: PointwiseConfig::new(c_in, c_out).init(device),
            bn: BatchNormConfig::new(c_out).init(device),
        }
    }

    /// `[B, C_in, N] -> [B, C_out, N]`, before the activation.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        self.bn.forward(self.conv.forward(x))
    }
}

/// A fully connected layer and its BatchNorm over `[B, C]`.
#[derive(Module, Debug)]
pub struct DenseBn {
    pub fc: Linear,
    pub bn: BatchNorm,
}

impl DenseBn {
    pub fn new(d_in: usize, d_out: usize, bias: bool, device: &Device) -> Self {
        DenseBn {
            fc: LinearConfig::new(d_in, d_out).with_bias(bias).init(device),
            bn: BatchNormConfig::new(d_out).init(device),
        }
    }

    /// `[B, D_in] -> [B, D_out]`, before the activation.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.bn.forward(self.fc.forward(x))
    }
}

/// The features through the PAM when there is one, unchanged otherwise (`[B, C, N]`).
pub fn attend(pam: &Option<Pam>, x: Tensor<3>) -> Tensor<3> {
    match pam {
        Some(pam) => pam.forward(x),
        None => x,
    }
}
