//! PointNet classification (Qi et al. 2017; charlesq34/pointnet `models/pointnet_cls.py`) with
//! optional PAMs on its per-point features.
//!
//! `points [B, 3, N]` -> input T-Net (3x3) -> shared MLP 64, 64 -> feature T-Net (64x64) -> shared
//! MLP 64, 128, 1024 -> max over the points -> FC 512, 256 (BatchNorm, ReLU, dropout) -> logits.
//! Every shared-MLP layer is a 1x1 conv with bias, BatchNorm and ReLU, as in the TF original.
//! PAMs go after the ReLU of the per-point stages named by [`PointNetSite`], before the pooling.

use burn::nn::{Dropout, DropoutConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;
use serde::{Deserialize, Serialize};

use super::blocks::{DenseBn, PointBn, attend};
use super::tnet::{TNet, apply_transform, feature_transform_regulariser};
use crate::model::pam::{Pam, PamConfig};

/// A per-point stage of PointNet after which a PAM can go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PointNetSite {
    /// The 64-d features right after the feature transform (before conv3).
    FeatureTransform,
    /// conv3's 64-d output: the first layer of the shared MLP (64, 128, 1024).
    Mlp64,
    /// conv4's 128-d output.
    Mlp128,
    /// conv5's 1024-d output, before the max-pool.
    Mlp1024,
}

impl PointNetSite {
    /// The paper's placement: the 64-, 128- and 1024-d outputs of the shared MLP after the
    /// feature transform, +215,411 parameters at r = 16 with CAP BatchNorm.
    pub fn paper() -> Vec<PointNetSite> {
        vec![
            PointNetSite::Mlp64,
            PointNetSite::Mlp128,
            PointNetSite::Mlp1024,
        ]
    }

    /// Channels of the features at this site.
    pub fn channels(self) -> usize {
        match self {
            PointNetSite::FeatureTransform | PointNetSite::Mlp64 => 64,
            PointNetSite::Mlp128 => 128,
            PointNetSite::Mlp1024 => 1024,
        }
    }
}

/// PointNet's configuration; `PointNetConfig::new()` is the original network with PAMs at
/// [`PointNetSite::paper`], [`PointNetConfig::plain`] the original alone.
#[derive(Config, Debug, PartialEq)]
pub struct PointNetConfig {
    /// Classes (ModelNet40: 40).
    #[config(default = 40)]
    pub num_classes: usize,
    /// The 3x3 input transform.
    #[config(default = true)]
    pub input_transform: bool,
    /// The 64x64 feature transform (and its regulariser).
    #[config(default = true)]
    pub feature_transform: bool,
    /// Dropout probability after fc1 and fc2 (the original keeps 0.7).
    #[config(default = 0.3)]
    pub dropout: f64,
    /// The PAMs' options. CAP BatchNorm is on: ModelNet40 trains with batch 32, so its batch
    /// statistics exist, and it gives the per-site counts 945 / 3,521 / 210,945 the tests pin.
    #[config(default = "PamConfig::new().with_channel_batch_norm(true)")]
    pub pam: PamConfig,
    /// Where the PAMs go; empty: plain PointNet.
    #[config(default = "PointNetSite::paper()")]
    pub sites: Vec<PointNetSite>,
}

impl PointNetConfig {
    /// The original PointNet, no attention.
    pub fn plain() -> Self {
        PointNetConfig::new().with_sites(Vec::new())
    }

    pub fn init(&self, device: &Device) -> PointNet {
        let pam_at = |site: PointNetSite| {
            self.sites
                .contains(&site)
                .then(|| self.pam.init(site.channels(), device))
        };
        PointNet {
            input_tnet: self.input_transform.then(|| TNet::new(3, device)),
            conv1: PointBn::new(3, 64, device),
            conv2: PointBn::new(64, 64, device),
            feature_tnet: self.feature_transform.then(|| TNet::new(64, device)),
            conv3: PointBn::new(64, 64, device),
            conv4: PointBn::new(64, 128, device),
            conv5: PointBn::new(128, 1024, device),
            fc1: DenseBn::new(1024, 512, true, device),
            fc2: DenseBn::new(512, 256, true, device),
            fc3: LinearConfig::new(256, self.num_classes).init(device),
            dropout: DropoutConfig::new(self.dropout).init(),
            pam_feature_transform: pam_at(PointNetSite::FeatureTransform),
            pam_mlp64: pam_at(PointNetSite::Mlp64),
            pam_mlp128: pam_at(PointNetSite::Mlp128),
            pam_mlp1024: pam_at(PointNetSite::Mlp1024),
        }
    }
}

/// What a PointNet forward pass gives.
#[derive(Debug, Clone)]
pub struct PointNetOutput {
    /// `[B, classes]`, before the softmax.
    pub logits: Tensor<2>,
    /// The feature transform `A [B, 64, 64]`, for [`PointNetOutput::regulariser`]; `None`
    /// without a feature T-Net.
    pub feature_transform: Option<Tensor<3>>,
}

impl PointNetOutput {
    /// The feature-transform regulariser to add to the loss (`[1]`), if there is a feature
    /// transform.
    pub fn regulariser(&self) -> Option<Tensor<1>> {
        self.feature_transform
            .as_ref()
            .map(feature_transform_regulariser)
    }
}

/// PointNet for classification.
#[derive(Module, Debug)]
pub struct PointNet {
    pub input_tnet: Option<TNet>,
    pub conv1: PointBn,
    pub conv2: PointBn,
    pub feature_tnet: Option<TNet>,
    pub conv3: PointBn,
    pub conv4: PointBn,
    pub conv5: PointBn,
    pub fc1: DenseBn,
    pub fc2: DenseBn,
    pub fc3: Linear,
    /// Active only on an autodiff device, like BatchNorm's batch statistics.
    pub dropout: Dropout,
    pub pam_feature_transform: Option<Pam>,
    pub pam_mlp64: Option<Pam>,
    pub pam_mlp128: Option<Pam>,
    pub pam_mlp1024: Option<Pam>,
}

impl PointNet {
    /// `points [B, 3, N]` (any unit; ModelNet40 clouds are normalised to the unit sphere).
    pub fn forward(&self, points: Tensor<3>) -> PointNetOutput {
        let [b, _, _] = points.dims();
        let x = match &self.input_tnet {
            Some(tnet) => apply_transform(tnet.forward(points.clone()), points),
            None => points,
        };
        let x = relu(self.conv1.forward(x));
        let x = relu(self.conv2.forward(x));
        let (x, feature_transform) = match &self.feature_tnet {
            Some(tnet) => {
                let a = tnet.forward(x.clone());
                (apply_transform(a.clone(), x), Some(a))
            }
            None => (x, None),
        };
        let x = attend(&self.pam_feature_transform, x);
        let x = attend(&self.pam_mlp64, relu(self.conv3.forward(x)));
        let x = attend(&self.pam_mlp128, relu(self.conv4.forward(x)));
        let x = attend(&self.pam_mlp1024, relu(self.conv5.forward(x)));
        let [_, c, _] = x.dims();
        let global = x.max_dim(2).reshape([b, c]);
        let h = self.dropout.forward(relu(self.fc1.forward(global)));
        let h = self.dropout.forward(relu(self.fc2.forward(h)));
        PointNetOutput {
            logits: self.fc3.forward(h),
            feature_transform,
        }
    }

    /// The network's PAMs, in forward order.
    pub fn pams(&self) -> Vec<&Pam> {
        [
            &self.pam_feature_transform,
            &self.pam_mlp64,
            &self.pam_mlp128,
            &self.pam_mlp1024,
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weights::named::trainable_params;
    use burn::tensor::{Distribution, Tolerance};

    /// PyTorch-style parameter counts (weights + biases, BatchNorm gamma + beta).
    fn conv_bn(c_in: usize, c_out: usize) -> usize {
        c_in * c_out + c_out + 2 * c_out
    }
    fn fc(d_in: usize, d_out: usize) -> usize {
        d_in * d_out + d_out
    }

    #[test]
    fn plain_pointnet_has_3_480_049_parameters() {
        let _rng = crate::device_rng::lock();
        // T-Net(K): conv K->64, 64->128, 128->1024 (+BN), fc 1024->512, 512->256 (+BN), fc 256->K*K.
        let tnet = |k: usize| {
            conv_bn(k, 64)
                + conv_bn(64, 128)
                + conv_bn(128, 1024)
                + fc(1024, 512)
                + 2 * 512
                + fc(512, 256)
                + 2 * 256
                + fc(256, k * k)
        };
        // = 384 + 8,576 + 134,144 + 525,824 + 131,840 + 2,313 = 803,081
        assert_eq!(tnet(3), 803_081);
        // = 4,288 + 8,576 + 134,144 + 525,824 + 131,840 + 1,052,672 = 1,857,344
        assert_eq!(tnet(64), 1_857_344);
        // conv1..conv5 = 384 + 4,288 + 4,288 + 8,576 + 134,144; fc1, fc2 with BN = 525,824 + 131,840;
        // fc3 = 10,280: 819,624.
        let trunk = conv_bn(3, 64)
            + conv_bn(64, 64)
            + conv_bn(64, 64)
            + conv_bn(64, 128)
            + conv_bn(128, 1024)
            + fc(1024, 512)
            + 2 * 512
            + fc(512, 256)
            + 2 * 256
            + fc(256, 40);
        assert_eq!(trunk, 819_624);
        let device = Device::flex();
        let net = PointNetConfig::plain().init(&device);
        assert_eq!(trainable_params(&net), tnet(3) + tnet(64) + trunk);
        assert_eq!(trainable_params(&net), 3_480_049);

        let bare = PointNetConfig::plain()
            .with_input_transform(false)
            .with_feature_transform(false)
            .init(&device);
        assert_eq!(trainable_params(&bare), trunk);
    }

    #[test]
    fn pams_add_the_design_notes_945_3_521_and_210_945() {
        let _rng = crate::device_rng::lock();
        let device = Device::flex();
        let plain = trainable_params(&PointNetConfig::plain().init(&device));
        let with = PointNetConfig::new().init(&device);
        let per_pam: Vec<usize> = with.pams().into_iter().map(trainable_params).collect();
        assert_eq!(per_pam, vec![945, 3_521, 210_945]);
        assert_eq!(trainable_params(&with) - plain, 215_411);
    }

    #[test]
    fn output_shapes_with_and_without_pams() {
        let device = Device::flex();
        let _rng = crate::device_rng::seeded(&device, 1);
        let points = Tensor::<3>::random([2, 3, 64], Distribution::Normal(0.0, 1.0), &device);
        for config in [
            PointNetConfig::plain(),
            PointNetConfig::new(),
            PointNetConfig::new()
                .with_num_classes(10)
                .with_feature_transform(false)
                .with_sites(vec![PointNetSite::FeatureTransform]),
        ] {
            let out = config.init(&device).forward(points.clone());
            assert_eq!(out.logits.dims(), [2, config.num_classes]);
            assert_eq!(
                out.feature_transform.as_ref().map(|a| a.dims()),
                config.feature_transform.then_some([2, 64, 64])
            );
            assert_eq!(out.regulariser().is_some(), config.feature_transform);
        }
    }

    #[test]
    fn logits_do_not_depend_on_the_point_order() {
        let device = Device::flex();
        let _rng = crate::device_rng::seeded(&device, 2);
        let net = PointNetConfig::new().init(&device);
        let n: usize = 64;
        let points = Tensor::<3>::random([2, 3, n], Distribution::Normal(0.0, 1.0), &device);
        // A fixed derangement: point i goes to (17 i + 5) mod 64 (17 is coprime with 64).
        let perm: Vec<i32> = (0..n as i32).map(|i| (17 * i + 5) % n as i32).collect();
        let perm = Tensor::<1, Int>::from_data(TensorData::new(perm, [n]), &device);
        let shuffled = points.clone().select(2, perm);
        let a = net.forward(points).logits.into_data();
        let b = net.forward(shuffled).logits.into_data();
        a.assert_approx_eq::<f32>(&b, Tolerance::absolute(1e-4));
    }

    #[test]
    fn one_backward_reaches_the_first_and_last_layers() {
        let device = Device::flex().autodiff();
        let _rng = crate::device_rng::seeded(&device, 3);
        let net = PointNetConfig::new().init(&device);
        // B = 4: BatchNorm over a batch of two maps every input to +-1, so its backward is zero.
        let points = Tensor::<3>::random([4, 3, 32], Distribution::Normal(0.0, 1.0), &device);
        let out = net.forward(points);
        let weights = Tensor::<2>::random([4, 40], Distribution::Normal(0.0, 1.0), &device);
        let loss = (out.logits.clone() * weights).sum() + out.regulariser().unwrap().sum();
        let grads = loss.backward();
        for (name, grad) in [
            ("conv1", net.conv1.conv.weight.grad(&grads)),
            ("fc3", net.fc3.weight.grad(&grads)),
            (
                "feature T-Net transform",
                net.feature_tnet
                    .as_ref()
                    .unwrap()
                    .transform
                    .weight
                    .grad(&grads),
            ),
            (
                "PAM 1024 GAP reduce",
                net.pam_mlp1024
                    .as_ref()
                    .unwrap()
                    .geometric
                    .as_ref()
                    .unwrap()
                    .reduce
                    .weight
                    .grad(&grads),
            ),
        ] {
            let grad = grad.unwrap_or_else(|| panic!("{name} has no gradient"));
            let norm = grad.abs().sum().into_scalar::<f32>();
            assert!(norm > 0.0 && norm.is_finite(), "{name}: |grad| = {norm}");
        }
    }
}
