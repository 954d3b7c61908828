//! DGCNN classification (Wang et al. 2019; WangYueFt/dgcnn `pytorch/model.py`) with optional
//! PAMs after its EdgeConvs.
//!
//! Four EdgeConvs (64, 64, 128, 256) on a kNN graph rebuilt in feature space before each one,
//! their outputs concatenated (512) and embedded to 1024 (no-bias 1x1 conv, BatchNorm,
//! LeakyReLU 0.2), pooled by concat(max, mean) over the points (2048), then Linear 512 (no bias)
//! and 256 with BatchNorm, LeakyReLU and dropout, and Linear to the logits.
//!
//! Features are channels-last `[B, N, C]` inside the network (the kNN gather picks rows); PAMs
//! take channels-first `[B, C, N]`, so each one is wrapped in a transpose.

use burn::nn::{BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::leaky_relu;
use serde::{Deserialize, Serialize};

use super::blocks::DenseBn;
use super::knn::{KnnMethod, edge_features, gather_neighbours, knn};
use crate::model::pam::{Pam, PamConfig};

const SLOPE: f64 = 0.2;
/// EdgeConv output widths.
const WIDTHS: [usize; 4] = [64, 64, 128, 256];

/// A stage of DGCNN after which a PAM can go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DgcnnSite {
    /// EdgeConv 1's output x1 (64).
    Edge1,
    /// x2 (64).
    Edge2,
    /// x3 (128).
    Edge3,
    /// x4 (256).
    Edge4,
    /// The embedding (emb_dims, 1024), before the pooling.
    Embedding,
}

impl DgcnnSite {
    /// The paper's placement: after x1..x4, +18,980 parameters at r = 16 with CAP BatchNorm.
    pub fn paper() -> Vec<DgcnnSite> {
        vec![
            DgcnnSite::Edge1,
            DgcnnSite::Edge2,
            DgcnnSite::Edge3,
            DgcnnSite::Edge4,
        ]
    }
}

/// DGCNN's configuration; `DgcnnConfig::new()` is the original network with PAMs at
/// [`DgcnnSite::paper`], [`DgcnnConfig::plain`] the original alone.
#[derive(Config, Debug, PartialEq)]
pub struct DgcnnConfig {
    /// Classes (ModelNet40: 40).
    #[config(default = 40)]
    pub num_classes: usize,
    /// Neighbours per point, the point itself included.
    #[config(default = 20)]
    pub k: usize,
    /// Width of the embedding before the pooling.
    #[config(default = 1024)]
    pub emb_dims: usize,
    /// Dropout probability in the head.
    #[config(default = 0.5)]
    pub dropout: f64,
    /// Where the kNN top-k runs.
    #[config(default = "KnnMethod::Host")]
    pub knn: KnnMethod,
    /// The PAMs' options (CAP BatchNorm on: batch 32).
    #[config(default = "PamConfig::new().with_channel_batch_norm(true)")]
    pub pam: PamConfig,
    /// Where the PAMs go; empty: plain DGCNN.
    #[config(default = "DgcnnSite::paper()")]
    pub sites: Vec<DgcnnSite>,
}

impl DgcnnConfig {
    /// The original DGCNN, no attention.
    pub fn plain() -> Self {
        DgcnnConfig::new().with_sites(Vec::new())
    }

    pub fn init(&self, device: &Device) -> Dgcnn {
        let pam_at = |site: DgcnnSite, c: usize| {
            self.sites.contains(&site).then(|| self.pam.init(c, device))
        };
        let edge_sites = [
            DgcnnSite::Edge1,
            DgcnnSite::Edge2,
            DgcnnSite::Edge3,
            DgcnnSite::Edge4,
        ];
        let mut c_in = 3;
        let mut edges = Vec::new();
        let mut pam_edges = Vec::new();
        for (site, c_out) in edge_sites.into_iter().zip(WIDTHS) {
            edges.push(EdgeConv::new(c_in, c_out, device));
            pam_edges.push(pam_at(site, c_out));
            c_in = c_out;
        }
        let concat: usize = WIDTHS.iter().sum();
        Dgcnn {
            edges,
            pam_edges,
            embed: LinearConfig::new(concat, self.emb_dims)
                .with_bias(false)
                .init(device),
            embed_bn: BatchNormConfig::new(self.emb_dims).init(device),
            pam_embedding: pam_at(DgcnnSite::Embedding, self.emb_dims),
            fc1: DenseBn::new(2 * self.emb_dims, 512, false, device),
            fc2: DenseBn::new(512, 256, true, device),
            fc3: LinearConfig::new(256, self.num_classes).init(device),
            dropout: DropoutConfig::new(self.dropout).init(),
            k: self.k,
            knn: self.knn,
        }
    }
}

/// One EdgeConv: `max_j LeakyReLU(BN(W concat(x_j - x_i, x_i)))` over the k neighbours j of i.
#[derive(Module, Debug)]
pub struct EdgeConv {
    /// The 1x1 conv, no bias: weight `[2C, C_out]`, the rows for `x_j - x_i` first.
    pub conv: Linear,
    pub bn: BatchNorm,
}

impl EdgeConv {
    pub fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        EdgeConv {
            conv: LinearConfig::new(2 * c_in, c_out)
                .with_bias(false)
                .init(device),
            bn: BatchNormConfig::new(c_out).init(device),
        }
    }

    /// `x [B, N, C]`, neighbours `idx [B, N, k]` -> `[B, N, C_out]`.
    ///
    /// The conv is linear, so `W_d (x_j - x_i) + W_c x_i = W_d x_j + (W_c - W_d) x_i`: both
    /// products run once per point and only their sum is spread over the edges, which is k
    /// times fewer multiplies than the conv on `[B, N, k, 2C]` edge features and the same
    /// numbers ([`EdgeConv::forward_edges`] is that form, kept as the reference).
    pub fn forward(&self, x: Tensor<3>, idx: Tensor<3, Int>) -> Tensor<3> {
        let [b, n, c] = x.dims();
        let w = self.conv.weight.val();
        let [_, c_out] = w.dims();
        let w_diff = w.clone().slice(s![0..c, ..]);
        let w_centre = w.slice(s![c..2 * c, ..]);
        let rows = x.reshape([b * n, c]);
        let neighbour = rows.clone().matmul(w_diff.clone()).reshape([b, n, c_out]);
        let centre = rows.matmul(w_centre - w_diff).reshape([b, n, 1, c_out]);
        self.finish(gather_neighbours(neighbour, idx) + centre)
    }

    /// The same output from the explicit edge features `concat(x_j - x_i, x_i)`.
    pub fn forward_edges(&self, x: Tensor<3>, idx: Tensor<3, Int>) -> Tensor<3> {
        let e = edge_features(x, idx);
        let [b, n, k, c2] = e.dims();
        let y = self.conv.forward(e.reshape([b * n * k, c2]));
        let [_, c_out] = y.dims();
        self.finish(y.reshape([b, n, k, c_out]))
    }

    /// BatchNorm (over every edge), LeakyReLU and the max over the neighbours:
    /// `[B, N, k, C_out] -> [B, N, C_out]`.
    fn finish(&self, edges: Tensor<4>) -> Tensor<3> {
        let [b, n, k, c] = edges.dims();
        let y = leaky_relu(self.bn.forward(edges.reshape([b * n * k, c])), SLOPE);
        y.reshape([b, n, k, c]).max_dim(2).reshape([b, n, c])
    }
}

/// DGCNN for classification.
#[derive(Module, Debug)]
pub struct Dgcnn {
    pub edges: Vec<EdgeConv>,
    /// One slot per EdgeConv.
    pub pam_edges: Vec<Option<Pam>>,
    /// `512 -> emb_dims`, no bias.
    pub embed: Linear,
    pub embed_bn: BatchNorm,
    pub pam_embedding: Option<Pam>,
    /// `2 emb_dims -> 512`, no bias.
    pub fc1: DenseBn,
    pub fc2: DenseBn,
    pub fc3: Linear,
    pub dropout: Dropout,
    pub k: usize,
    #[module(skip)]
    pub knn: KnnMethod,
}

/// A PAM on channels-last features `[B, N, C]`.
fn attend_rows(pam: &Option<Pam>, x: Tensor<3>) -> Tensor<3> {
    match pam {
        Some(pam) => pam.forward(x.swap_dims(1, 2)).swap_dims(1, 2),
        None => x,
    }
}

impl Dgcnn {
    /// `points [B, 3, N]` -> logits `[B, classes]`. Needs `N >= k`.
    pub fn forward(&self, points: Tensor<3>) -> Tensor<2> {
        let [b, _, n] = points.dims();
        let mut x = points.swap_dims(1, 2);
        let mut outputs = Vec::with_capacity(self.edges.len());
        for (edge, pam) in self.edges.iter().zip(&self.pam_edges) {
            let idx = knn(x.clone(), self.k, self.knn);
            x = attend_rows(pam, edge.forward(x, idx));
            outputs.push(x.clone());
        }
        let x = Tensor::cat(outputs, 2);
        let [_, _, c] = x.dims();
        let x = self.embed.forward(x.reshape([b * n, c]));
        let [_, e] = x.dims();
        let x = leaky_relu(self.embed_bn.forward(x), SLOPE).reshape([b, n, e]);
        let x = attend_rows(&self.pam_embedding, x);
        let pooled = Tensor::cat(
            vec![
                x.clone().max_dim(1).reshape([b, e]),
                x.mean_dim(1).reshape([b, e]),
            ],
            1,
        );
        let h = self
            .dropout
            .forward(leaky_relu(self.fc1.forward(pooled), SLOPE));
        let h = self.dropout.forward(leaky_relu(self.fc2.forward(h), SLOPE));
        self.fc3.forward(h)
    }

    /// The network's PAMs, in forward order.
    pub fn pams(&self) -> Vec<&Pam> {
        self.pam_edges
            .iter()
            .chain(std::iter::once(&self.pam_embedding))
            .flatten()
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weights::named::trainable_params;
    use burn::tensor::{Distribution, Tolerance};

    #[test]
    fn plain_dgcnn_has_1_809_576_parameters() {
        let _rng = crate::device_rng::lock();
        // PyTorch-style counts: weights (+ biases), BatchNorm gamma + beta.
        let bn = |c: usize| 2 * c;
        let edge = |c_in: usize, c_out: usize| 2 * c_in * c_out + bn(c_out);
        // 512 + 8,320 + 16,640 + 66,048
        let edges = edge(3, 64) + edge(64, 64) + edge(64, 128) + edge(128, 256);
        assert_eq!(edges, 91_520);
        let embed = 512 * 1024 + bn(1024); // 526,336
        let head = (2048 * 512 + bn(512)) // 1,049,600, no bias
            + (512 * 256 + 256 + bn(256)) // 131,840
            + (256 * 40 + 40); // 10,280
        assert_eq!(edges + embed + head, 1_809_576);
        let net = DgcnnConfig::plain().init(&Device::flex());
        assert_eq!(trainable_params(&net), 1_809_576);
    }

    #[test]
    fn pams_add_the_design_notes_18_980_and_210_945() {
        let _rng = crate::device_rng::lock();
        let device = Device::flex();
        let plain = trainable_params(&DgcnnConfig::plain().init(&device));
        let with = DgcnnConfig::new().init(&device);
        let per_pam: Vec<usize> = with.pams().into_iter().map(trainable_params).collect();
        assert_eq!(per_pam, vec![945, 945, 3_521, 13_569]);
        assert_eq!(trainable_params(&with) - plain, 18_980);
        let mut sites = DgcnnSite::paper();
        sites.push(DgcnnSite::Embedding);
        let all = DgcnnConfig::new().with_sites(sites).init(&device);
        assert_eq!(trainable_params(&all) - plain, 18_980 + 210_945);
    }

    #[test]
    fn output_shapes_with_and_without_pams() {
        let device = Device::flex();
        let _rng = crate::device_rng::seeded(&device, 4);
        let points = Tensor::<3>::random([2, 3, 64], Distribution::Normal(0.0, 1.0), &device);
        for config in [
            DgcnnConfig::plain().with_k(4),
            DgcnnConfig::new().with_k(4).with_knn(KnnMethod::Device),
            DgcnnConfig::new()
                .with_k(4)
                .with_num_classes(10)
                .with_emb_dims(64)
                .with_sites(vec![DgcnnSite::Edge2, DgcnnSite::Embedding]),
        ] {
            let logits = config.init(&device).forward(points.clone());
            assert_eq!(logits.dims(), [2, config.num_classes]);
        }
    }

    #[test]
    fn edgeconv_factored_form_equals_the_conv_on_edge_features() {
        let device = Device::flex();
        let _rng = crate::device_rng::seeded(&device, 5);
        let conv = EdgeConv::new(6, 8, &device);
        let x = Tensor::<3>::random([2, 16, 6], Distribution::Normal(0.0, 1.0), &device);
        let idx = knn(x.clone(), 4, KnnMethod::Device);
        let fast = conv.forward(x.clone(), idx.clone()).into_data();
        let reference = conv.forward_edges(x, idx).into_data();
        fast.assert_approx_eq::<f32>(&reference, Tolerance::absolute(1e-5));
    }

    #[test]
    fn one_backward_reaches_the_first_and_last_layers() {
        let device = Device::flex().autodiff();
        let _rng = crate::device_rng::seeded(&device, 6);
        let net = DgcnnConfig::new().with_k(4).init(&device);
        // B = 4: BatchNorm over a batch of two maps every input to +-1, so its backward is zero.
        let points = Tensor::<3>::random([4, 3, 32], Distribution::Normal(0.0, 1.0), &device);
        let weights = Tensor::<2>::random([4, 40], Distribution::Normal(0.0, 1.0), &device);
        let grads = (net.forward(points) * weights).sum().backward();
        let pam = net.pam_edges[0].as_ref().unwrap();
        for (name, grad) in [
            ("edge 1", net.edges[0].conv.weight.grad(&grads)),
            ("fc3", net.fc3.weight.grad(&grads)),
            (
                "PAM x1 CAP fc1",
                pam.channel.as_ref().unwrap().fc1.weight.grad(&grads),
            ),
        ] {
            let grad = grad.unwrap_or_else(|| panic!("{name} has no gradient"));
            let norm = grad.abs().sum().into_scalar::<f32>();
            assert!(norm > 0.0 && norm.is_finite(), "{name}: |grad| = {norm}");
        }
    }
}
