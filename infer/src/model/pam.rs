//! The Point-wise Attention Module (PAM) of Song, Lee and Kim (2020).
//!
//! For point features `F` of shape `[B, C, N]`:
//! - Channel Attention Path (CAP): `A_C = fc2(relu(fc1(mean_N F)))`, `C -> C/r -> C`, shape `[B, C, 1]`;
//! - Geometric Attention Path (GAP): a 1x1 conv `C -> C/r`, three 1x1 convs `C/r -> C/r` (each with
//!   BatchNorm over the points and ReLU: "PointNet without pooling"), a 1x1 conv `C/r -> 1`, shape
//!   `[B, 1, N]`;
//! - `F' = F + F * sigmoid(A_C + A_G)`, the paper's sum combination (BAM's code multiplies).
//!
//! The paper gives no code; the layer table follows docs/infer.md ("PAM and its options"). CAP has
//! no BatchNorm by default: DenseFusion trains with one sample per forward pass, and a BatchNorm
//! over a batch of one has no statistics.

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
        let attention = match (&self.channel, &self.geometric) {
            (None, None) => return x,
            (Some(c), None) => sigmoid(c.forward(x.clone())),
            (None, Some(g)) => sigmoid(g.forward(x.clone())),
            (Some(c), Some(g)) => sigmoid_of_sum(c.forward(x.clone()), g.forward(x.clone())),
        };
        x.clone() + x * attention
    }
}

/// Largest exponent whose `exp` is finite in f32 (`e^88.7` overflows).
const EXP_LIMIT: f64 = 87.0;

/// `sigmoid(a_c + a_g)` for `a_c [B, C, 1]` and `a_g [B, 1, N]`, as `1 / (1 + e^-(a_c + m)
/// e^-(a_g - m))`: C + N exponentials instead of C N. The CPU backends evaluate `exp` one
/// element at a time, and the C N sigmoids were a quarter of the estimator's point-part time.
///
/// The shift `m = (min a_g - min a_c) / 2` balances the two factors, so that neither
/// exponent exceeds `-(min a_c + min a_g) / 2`: when every `a_c + a_g >= -174` no factor
/// overflows and the result is the sigmoid to rounding (the product is as accurate as the
/// sum's own exponential). Beyond that the exponents are clamped at 87, so the result stays in
/// [0, 1] and is never NaN.
pub fn sigmoid_of_sum(a_c: Tensor<3>, a_g: Tensor<3>) -> Tensor<3> {
    let shift = (a_g.clone().min_dim(2) - a_c.clone().min_dim(1)) * 0.5;
    let factor = |exponent: Tensor<3>| exponent.clamp_max(EXP_LIMIT).exp();
    let p = factor((a_c + shift.clone()).neg()) * factor((a_g - shift).neg());
    (p + 1.0).recip()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(values: &[f32], device: &Device) -> Tensor<3> {
        Tensor::<1>::from_floats(values, device).reshape([1, values.len(), 1])
    }

    fn row(values: &[f32], device: &Device) -> Tensor<3> {
        Tensor::<1>::from_floats(values, device).reshape([1, 1, values.len()])
    }

    fn max_abs(a: Tensor<3>) -> f32 {
        a.abs().max().into_scalar()
    }

    /// Against the direct `sigmoid(a_c + a_g)`: small logits, saturating ones of both signs, and
    /// paths offset far from each other (a_c near +120, a_g near -110).
    #[test]
    fn sigmoid_of_sum_matches_the_direct_sigmoid() {
        let device = Device::default();
        let ramp = |n: usize, lo: f32, hi: f32| -> Vec<f32> {
            (0..n)
                .map(|i| lo + (hi - lo) * i as f32 / (n - 1) as f32)
                .collect()
        };
        let cases = [
            (ramp(16, -4.0, 4.0), ramp(40, -5.0, 5.0)),
            (ramp(16, -60.0, 90.0), ramp(40, -50.0, 50.0)),
            (ramp(16, 100.0, 140.0), ramp(40, -130.0, -90.0)),
        ];
        for (c, g) in cases {
            let (a_c, a_g) = (column(&c, &device), row(&g, &device));
            let direct = sigmoid(a_c.clone() + a_g.clone());
            let err = max_abs(sigmoid_of_sum(a_c, a_g) - direct);
            assert!(err < 3e-7, "a_c in [{}, {}]: max error {err}", c[0], c[15]);
        }
    }

    /// Logits far beyond f32's exponent range: no NaN, values in [0, 1].
    #[test]
    fn sigmoid_of_sum_stays_finite() {
        let device = Device::default();
        let a_c = column(&[300.0, -300.0, 0.0], &device);
        let a_g = row(&[250.0, -250.0, 0.0], &device);
        let got: Vec<f32> = sigmoid_of_sum(a_c, a_g)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert!(got.iter().all(|s| (0.0..=1.0).contains(s)), "{got:?}");
        assert_eq!(got[0], 1.0);
        assert_eq!(got[4], 0.0);
    }
}
