//! The Point-wise Attention Module (PAM) of Song, Lee and Kim (2020).
//!
//! For point features `F` of shape `[B, C, N]`:
//! - Channel Attention Path (CAP): `A_C = fc2(relu(fc1(mean_N F)))`, `C -> C/r -> C`, shape `[B, C, 1]`;
//! - Geometric Attention Path (GAP): a 1x1 conv `C -> C/r`, three 1x1 convs `C/r -> C/r` (each with
//!   BatchNorm over the points and ReLU: "PointNet without pooling"), a 1x1 conv `C/r -> 1`, shape
//!   `[B, 1, N]`;
//! - `F' = F + F * sigmoid(A_C + A_G)`, the paper's sum combination (BAM's code multiplies).
//!
//! The paper gives no code; the layer table follows docs/infer.md (after the design note's
//! section 8.3). CAP has no BatchNorm by default: DenseFusion trains with one sample per forward
//! pass, and a BatchNorm over a batch of one has no statistics.

use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid};
use serde::{Deserialize, Serialize};

use super::layers::{Pointwise, PointwiseConfig};

/// Which attention paths a PAM has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PamPaths {
    /// CAP and GAP: the paper's module.
    #[default]
    Both,
    /// Channel Attention Path only (the ablation's "CAP").
    ChannelOnly,
    /// Geometric Attention Path only (the ablation's "GAP").
    GeometricOnly,
    /// No attention: the network is plain DenseFusion.
    None,
}

impl PamPaths {
    /// Whether the module has a channel path.
    pub fn has_channel(self) -> bool {
        matches!(self, PamPaths::Both | PamPaths::ChannelOnly)
    }

    /// Whether the module has a geometric path.
    pub fn has_geometric(self) -> bool {
        matches!(self, PamPaths::Both | PamPaths::GeometricOnly)
    }
}

/// Options shared by every PAM of a network.
#[derive(Config, Debug, PartialEq)]
pub struct PamConfig {
    /// Reduction ratio r: the hidden width is `C / r`.
    #[config(default = 16)]
    pub reduction: usize,
    /// Which paths the modules have.
    #[config(default = "PamPaths::Both")]
    pub paths: PamPaths,
    /// Hidden 1x1 conv layers of the GAP after its reduction (the paper: three).
    #[config(default = 3)]
    pub geometric_layers: usize,
    /// BatchNorm after CAP's first Linear, as in BAM. Off by default (batch of one).
    #[config(default = false)]
    pub channel_batch_norm: bool,
}

impl PamConfig {
    /// The hidden width for `channels` input channels (at least 1).
    pub fn hidden(&self, channels: usize) -> usize {
        (channels / self.reduction.max(1)).max(1)
    }

    /// A module for `channels`-channel features.
    pub fn init(&self, channels: usize, device: &Device) -> Pam {
        let h = self.hidden(channels);
        let channel = self.paths.has_channel().then(|| ChannelAttention {
            fc1: LinearConfig::new(channels, h).init(device),
            norm: self
                .channel_batch_norm
                .then(|| BatchNormConfig::new(h).init(device)),
            fc2: LinearConfig::new(h, channels).init(device),
        });
        let geometric = self.paths.has_geometric().then(|| GeometricAttention {
            reduce: PointwiseConfig::new(channels, h).init(device),
            reduce_norm: BatchNormConfig::new(h).init(device),
            hidden: (0..self.geometric_layers)
                .map(|_| {
                    (
                        PointwiseConfig::new(h, h).init(device),
                        BatchNormConfig::new(h).init(device),
                    )
                })
                .collect(),
            out: PointwiseConfig::new(h, 1).init(device),
        });
        Pam { channel, geometric }
    }
}

/// CAP: an MLP on the mean over points.
#[derive(Module, Debug)]
pub struct ChannelAttention {
    pub fc1: Linear,
    pub norm: Option<BatchNorm>,
    pub fc2: Linear,
}

impl ChannelAttention {
    /// `[B, C, N] -> [B, C, 1]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, c, _] = x.dims();
        let mut a = self.fc1.forward(x.mean_dim(2).reshape([b, c]));
        if let Some(norm) = &self.norm {
            a = norm.forward(a);
        }
        self.fc2.forward(relu(a)).reshape([b, c, 1])
    }
}

/// GAP: a per-point MLP down to one channel.
#[derive(Module, Debug)]
pub struct GeometricAttention {
    pub reduce: Pointwise,
    pub reduce_norm: BatchNorm,
    pub hidden: Vec<(Pointwise, BatchNorm)>,
    pub out: Pointwise,
}

impl GeometricAttention {
    /// `[B, C, N] -> [B, 1, N]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let mut a = relu(self.reduce_norm.forward(self.reduce.forward(x)));
        for (conv, norm) in &self.hidden {
            a = relu(norm.forward(conv.forward(a)));
        }
        self.out.forward(a)
    }
}

/// One Point-wise Attention Module.
#[derive(Module, Debug)]
pub struct Pam {
    pub channel: Option<ChannelAttention>,
    pub geometric: Option<GeometricAttention>,
}

impl Pam {
    /// `F + F * sigmoid(A_C + A_G)`, `[B, C, N] -> [B, C, N]`; the identity without paths.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let logits = match (&self.channel, &self.geometric) {
            (None, None) => return x,
            (Some(c), None) => c.forward(x.clone()),
            (None, Some(g)) => g.forward(x.clone()),
            (Some(c), Some(g)) => c.forward(x.clone()) + g.forward(x.clone()),
        };
        x.clone() + x * sigmoid(logits)
    }
}
