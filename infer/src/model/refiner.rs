//! The iterative refiner (DenseFusion's `PoseRefineNet`): the cloud, moved into the current
//! estimate's object frame, and the estimator's embedding give one global correction (q, t).

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::fusion::{FusionConfig, PoseNetFeat};
use super::layers::select_object;
use super::pam::{PamConfig, PamPaths};
use super::sites::PamSite;

/// The refiner's configuration; no PAM by default (the paper's 21.44 M base excludes the
/// refiner, so whether it had modules is unknown).
#[derive(Config, Debug, PartialEq)]
pub struct PoseRefineNetConfig {
    pub num_points: usize,
    pub num_objects: usize,
    /// Channels of the estimator's embedding it consumes.
    #[config(default = 32)]
    pub embedding: usize,
    #[config(default = "FusionConfig::new()")]
    pub fusion: FusionConfig,
    /// Widths of the two hidden Linear layers of each head.
    #[config(default = "[512, 128]")]
    pub head: [usize; 2],
    #[config(default = "PamConfig::new()")]
    pub pam: PamConfig,
    /// PAM sites in the refiner's fusion trunk (head sites are not allowed).
    #[config(default = "Vec::new()")]
    pub sites: Vec<PamSite>,
}

impl PoseRefineNetConfig {
    /// Checks the sites exist in the refiner.
    pub fn validate(&self) -> Result<(), String> {
        match self.sites.iter().find(|s| !s.in_refiner()) {
            Some(site) => Err(format!(
                "refiner PAM site {site:?}: the refiner's heads are global Linear layers; allowed \
                 sites are pointfeat1, pointfeat2, conv5, conv6"
            )),
            None => Ok(()),
        }
    }

    pub fn init(&self, device: &Device) -> PoseRefineNet {
        let sites = if self.pam.paths == PamPaths::None {
            Vec::new()
        } else {
            self.sites.clone()
        };
        let feat = PoseNetFeat::new(
            &self.fusion,
            self.embedding,
            true,
            PamSite::fusion(&sites),
            &self.pam,
            device,
        );
        let head = |per_object: usize| RefineHead {
            fc1: LinearConfig::new(self.fusion.c6, self.head[0]).init(device),
            fc2: LinearConfig::new(self.head[0], self.head[1]).init(device),
            fc3: LinearConfig::new(self.head[1], per_object * self.num_objects).init(device),
        };
        PoseRefineNet {
            feat,
            head_r: head(4),
            head_t: head(3),
            num_objects: self.num_objects,
        }
    }
}

/// Linear -> ReLU -> Linear -> ReLU -> Linear on the global feature.
#[derive(Module, Debug)]
pub struct RefineHead {
    pub fc1: Linear,
    pub fc2: Linear,
    pub fc3: Linear,
}

impl RefineHead {
    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.fc3
            .forward(relu(self.fc2.forward(relu(self.fc1.forward(x)))))
    }
}

/// The refiner network.
#[derive(Module, Debug)]
pub struct PoseRefineNet {
    pub feat: PoseNetFeat,
    pub head_r: RefineHead,
    pub head_t: RefineHead,
    pub num_objects: usize,
}

impl PoseRefineNet {
    /// `points [B, N, 3]` (metres, in the current estimate's object frame), `emb [B, E, N]`,
    /// `obj [B]` -> `(q [B, 4] unnormalised, t [B, 3] metres)`, the correction to compose.
    pub fn forward(
        &self,
        points: Tensor<3>,
        emb: Tensor<3>,
        obj: Tensor<1, Int>,
    ) -> (Tensor<2>, Tensor<2>) {
        let x = self.feat.forward_global(points.swap_dims(1, 2), emb);
        let [b, _] = x.dims();
        let k = self.num_objects;
        let pick = |y: Tensor<2>, obj: Tensor<1, Int>| {
            let [_, c] = y.dims();
            select_object(y.reshape([b, c, 1]), obj, k).reshape([b, c / k])
        };
        let r = pick(self.head_r.forward(x.clone()), obj.clone());
        let t = pick(self.head_t.forward(x), obj);
        (r, t)
    }
}
