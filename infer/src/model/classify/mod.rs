//! Point-cloud classifiers for the PAM paper's ModelNet40 experiments: PointNet and DGCNN, each
//! with optional PAMs before the global pooling, behind one [`Classifier`] so training treats
//! them alike.
//!
//! Input clouds are channels-first `[B, 3, N]`, like DenseFusion's point features.

pub mod blocks;
pub mod dgcnn;
pub mod knn;
pub mod pointnet;
pub mod tnet;

use burn::prelude::*;

pub use dgcnn::{Dgcnn, DgcnnConfig, DgcnnSite, EdgeConv};
pub use knn::KnnMethod;
pub use pointnet::{PointNet, PointNetConfig, PointNetOutput, PointNetSite};
pub use tnet::{TNet, feature_transform_regulariser};

use crate::model::pam::Pam;
use crate::weights::named::{collect, is_running_stat};

/// Which classifier, with its options.
#[derive(Config, Debug, PartialEq)]
pub enum ClassifierConfig {
    PointNet(PointNetConfig),
    Dgcnn(DgcnnConfig),
}

impl ClassifierConfig {
    pub fn init(&self, device: &Device) -> Classifier {
        match self {
            ClassifierConfig::PointNet(c) => Classifier::PointNet(c.init(device)),
            ClassifierConfig::Dgcnn(c) => Classifier::Dgcnn(c.init(device)),
        }
    }
}

/// A PointNet or a DGCNN.
// burn has no `Module` for `Box`, and a run holds one classifier: the size gap costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum Classifier {
    PointNet(PointNet),
    Dgcnn(Dgcnn),
}

/// A classifier's forward pass: logits and the extra loss term, if the network has one.
#[derive(Debug, Clone)]
pub struct ClassifierOutput {
    /// `[B, classes]`, before the softmax.
    pub logits: Tensor<2>,
    /// PointNet's feature-transform regulariser (`[1]`, weight 0.001 included), to add to the
    /// loss; `None` for DGCNN and for PointNet without a feature transform.
    pub regulariser: Option<Tensor<1>>,
}

/// Parameter counts of a classifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamCounts {
    /// Trained parameters, as PyTorch's `sum(p.numel() for p in model.parameters())` counts
    /// them (BatchNorm gamma and beta, not its running statistics), as the papers count them.
    pub trainable: usize,
    /// The part of `trainable` in PAMs.
    pub pam: usize,
    /// BatchNorm running means and variances, which burn's `num_params()` also counts.
    pub running_stats: usize,
}

impl Classifier {
    /// `points [B, 3, N]` -> logits `[B, classes]`.
    pub fn forward(&self, points: Tensor<3>) -> Tensor<2> {
        match self {
            Classifier::PointNet(net) => net.forward(points).logits,
            Classifier::Dgcnn(net) => net.forward(points),
        }
    }

    /// The logits and the loss's regulariser, for training.
    pub fn forward_train(&self, points: Tensor<3>) -> ClassifierOutput {
        match self {
            Classifier::PointNet(net) => {
                let out = net.forward(points);
                ClassifierOutput {
                    regulariser: out.regulariser(),
                    logits: out.logits,
                }
            }
            Classifier::Dgcnn(net) => ClassifierOutput {
                logits: net.forward(points),
                regulariser: None,
            },
        }
    }

    /// The network's PAMs, in forward order.
    pub fn pams(&self) -> Vec<&Pam> {
        match self {
            Classifier::PointNet(net) => net.pams(),
            Classifier::Dgcnn(net) => net.pams(),
        }
    }

    /// Trainable, PAM and running-statistics counts.
    pub fn param_counts(&self) -> ParamCounts {
        let (trainable, running_stats) = split_counts(self);
        let pam = self.pams().into_iter().map(|p| split_counts(p).0).sum();
        ParamCounts {
            trainable,
            pam,
            running_stats,
        }
    }
}

/// `(trainable, running statistics)` element counts of a module.
fn split_counts<M: Module>(module: &M) -> (usize, usize) {
    let mut counts = (0, 0);
    for (path, tensor) in collect(module, false) {
        let size: usize = tensor.shape.iter().product();
        if is_running_stat(&path) {
            counts.1 += size;
        } else {
            counts.0 += size;
        }
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn counts_split_trained_weights_from_batchnorm_state() {
        let _rng = crate::device_rng::lock();
        let device = Device::flex();
        let net = ClassifierConfig::Dgcnn(DgcnnConfig::new()).init(&device);
        let counts = net.param_counts();
        assert_eq!(counts.trainable, 1_809_576 + 18_980);
        assert_eq!(counts.pam, 18_980);
        // BatchNorm widths: EdgeConvs 64 + 64 + 128 + 256, embedding 1024, head 512 + 256;
        // each PAM (r = 16) has a CAP BN and four GAP BNs of C/16 channels: 5 * (4 + 4 + 8 + 16).
        let bn_channels = 64 + 64 + 128 + 256 + 1024 + 512 + 256 + 5 * (4 + 4 + 8 + 16);
        assert_eq!(counts.running_stats, 2 * bn_channels);
        assert_eq!(
            net.num_params(),
            counts.trainable + counts.running_stats,
            "burn counts the running statistics too"
        );
    }

    #[test]
    fn both_classifiers_give_logits_and_only_pointnet_a_regulariser() {
        let device = Device::flex();
        let _rng = crate::device_rng::seeded(&device, 8);
        let points = Tensor::<3>::random([2, 3, 64], Distribution::Normal(0.0, 1.0), &device);
        for (config, has_reg) in [
            (ClassifierConfig::PointNet(PointNetConfig::new()), true),
            (ClassifierConfig::Dgcnn(DgcnnConfig::new().with_k(4)), false),
        ] {
            let net = config.init(&device);
            assert_eq!(net.forward(points.clone()).dims(), [2, 40]);
            let out = net.forward_train(points.clone());
            assert_eq!(out.logits.dims(), [2, 40]);
            assert_eq!(out.regulariser.is_some(), has_reg);
        }
    }

    #[test]
    fn configs_round_trip_through_json() {
        for config in [
            ClassifierConfig::PointNet(PointNetConfig::new().with_dropout(0.25)),
            ClassifierConfig::Dgcnn(DgcnnConfig::plain().with_knn(KnnMethod::Device)),
        ] {
            let json = serde_json::to_string(&config).unwrap();
            let back: ClassifierConfig = serde_json::from_str(&json).unwrap();
            assert_eq!(back, config, "{json}");
        }
        let json = serde_json::to_string(&DgcnnConfig::new()).unwrap();
        assert!(
            json.contains(r#""sites":["edge1","edge2","edge3","edge4"]"#),
            "{json}"
        );
    }

    /// Forward time of a tiny batch (B = 2, N = 64) per network, in the build profile that runs
    /// it: `cargo test -p pam-infer --lib classify::tests::forward_time -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing, prints only"]
    fn forward_time() {
        let device = Device::flex();
        let _rng = crate::device_rng::seeded(&device, 9);
        let points = Tensor::<3>::random([2, 3, 64], Distribution::Normal(0.0, 1.0), &device);
        for (name, config) in [
            (
                "PointNet",
                ClassifierConfig::PointNet(PointNetConfig::plain()),
            ),
            (
                "PointNet+PAM",
                ClassifierConfig::PointNet(PointNetConfig::new()),
            ),
            (
                "DGCNN k=4",
                ClassifierConfig::Dgcnn(DgcnnConfig::plain().with_k(4)),
            ),
            (
                "DGCNN+PAM k=4",
                ClassifierConfig::Dgcnn(DgcnnConfig::new().with_k(4)),
            ),
        ] {
            let net = config.init(&device);
            net.forward(points.clone()).into_data();
            let start = std::time::Instant::now();
            let reps = 3;
            for _ in 0..reps {
                net.forward(points.clone()).into_data();
            }
            println!(
                "{name}: {:.1} ms",
                start.elapsed().as_secs_f64() * 1e3 / reps as f64
            );
        }
    }
}
