//! DenseFusion's dense fusion of geometry and colour (`PoseNetFeat`), with optional PAMs.
//!
//! Geometry `x [B, 3, N]` (metres) and colour embedding `e [B, E, N]` each go through two 1x1
//! convs; their concatenations (`pointfeat_1`, 128 channels; `pointfeat_2`, 256) are fused by
//! conv5 and conv6, whose mean over points is the global feature. The output concatenates
//! `pointfeat_1`, `pointfeat_2` and the global feature tiled to every point (1408 channels).

use burn::prelude::*;
use burn::tensor::activation::relu;

use super::layers::{Pointwise, PointwiseConfig};
use super::pam::{Pam, PamConfig};

/// Widths of the fusion network, DenseFusion's by default.
#[derive(Config, Debug, PartialEq)]
pub struct FusionConfig {
    /// conv1 / e_conv1 output channels (each).
    #[config(default = 64)]
    pub c1: usize,
    /// conv2 / e_conv2 output channels (each).
    #[config(default = 128)]
    pub c2: usize,
    /// conv5 output channels.
    #[config(default = 512)]
    pub c5: usize,
    /// conv6 output channels (the global feature).
    #[config(default = 1024)]
    pub c6: usize,
}

impl FusionConfig {
    /// Channels of the per-point output of [`PoseNetFeat`].
    pub fn out_channels(&self) -> usize {
        2 * self.c1 + 2 * self.c2 + self.c6
    }
}

/// Where PAMs sit inside a fusion network (after the named stage's ReLU).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FusionPams {
    pub pointfeat_1: bool,
    pub pointfeat_2: bool,
    pub conv5: bool,
    pub conv6: bool,
}

/// The fusion trunk shared by the estimator (`global_only = false`) and the refiner.
#[derive(Module, Debug)]
pub struct PoseNetFeat {
    pub conv1: Pointwise,
    pub e_conv1: Pointwise,
    pub conv2: Pointwise,
    pub e_conv2: Pointwise,
    pub conv5: Pointwise,
    pub conv6: Pointwise,
    pub pam_pointfeat_1: Option<Pam>,
    pub pam_pointfeat_2: Option<Pam>,
    pub pam_conv5: Option<Pam>,
    pub pam_conv6: Option<Pam>,
}

impl PoseNetFeat {
    /// `conv5_input` is 256 channels for the estimator (pointfeat_2) and 384 for the refiner
    /// (pointfeat_1 + pointfeat_2).
    pub fn new(
        widths: &FusionConfig,
        embedding: usize,
        refiner: bool,
        pams: FusionPams,
        pam: &PamConfig,
        device: &Device,
    ) -> Self {
        let FusionConfig { c1, c2, c5, c6 } = *widths;
        let conv5_in = if refiner { 2 * c1 + 2 * c2 } else { 2 * c2 };
        let pam_at = |on: bool, c: usize| on.then(|| pam.init(c, device));
        PoseNetFeat {
            conv1: PointwiseConfig::new(3, c1).init(device),
            e_conv1: PointwiseConfig::new(embedding, c1).init(device),
            conv2: PointwiseConfig::new(c1, c2).init(device),
            e_conv2: PointwiseConfig::new(c1, c2).init(device),
            conv5: PointwiseConfig::new(conv5_in, c5).init(device),
            conv6: PointwiseConfig::new(c5, c6).init(device),
            pam_pointfeat_1: pam_at(pams.pointfeat_1, 2 * c1),
            pam_pointfeat_2: pam_at(pams.pointfeat_2, 2 * c2),
            pam_conv5: pam_at(pams.conv5, c5),
            pam_conv6: pam_at(pams.conv6, c6),
        }
    }

    fn attend(pam: &Option<Pam>, x: Tensor<3>) -> Tensor<3> {
        match pam {
            Some(pam) => pam.forward(x),
            None => x,
        }
    }

    /// The two per-point stages: `(pointfeat_1, pointfeat_2)`.
    fn point_stages(&self, points: Tensor<3>, emb: Tensor<3>) -> (Tensor<3>, Tensor<3>) {
        let x1 = relu(self.conv1.forward(points));
        let e1 = relu(self.e_conv1.forward(emb));
        let x2 = relu(self.conv2.forward(x1.clone()));
        let e2 = relu(self.e_conv2.forward(e1.clone()));
        let pf1 = Self::attend(&self.pam_pointfeat_1, Tensor::cat(vec![x1, e1], 1));
        let pf2 = Self::attend(&self.pam_pointfeat_2, Tensor::cat(vec![x2, e2], 1));
        (pf1, pf2)
    }

    fn global(&self, x: Tensor<3>) -> Tensor<3> {
        let x = Self::attend(&self.pam_conv5, relu(self.conv5.forward(x)));
        let x = Self::attend(&self.pam_conv6, relu(self.conv6.forward(x)));
        x.mean_dim(2)
    }

    /// Estimator: `points [B, 3, N]`, `emb [B, E, N]` -> per-point features `[B, C, N]`.
    pub fn forward(&self, points: Tensor<3>, emb: Tensor<3>) -> Tensor<3> {
        let [_, _, n] = points.dims();
        let (pf1, pf2) = self.point_stages(points, emb);
        let global = self.global(pf2.clone());
        let [b, c, _] = global.dims();
        Tensor::cat(vec![pf1, pf2, global.expand([b, c, n])], 1)
    }

    /// Refiner: `points [B, 3, N]`, `emb [B, E, N]` -> the global feature `[B, C6]`.
    pub fn forward_global(&self, points: Tensor<3>, emb: Tensor<3>) -> Tensor<2> {
        let (pf1, pf2) = self.point_stages(points, emb);
        let global = self.global(Tensor::cat(vec![pf1, pf2], 1));
        let [b, c, _] = global.dims();
        global.reshape([b, c])
    }
}
