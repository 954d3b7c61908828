//! PointNet's transform network (T-Net): predicts a `K x K` matrix from a point set, which
//! PointNet applies to the points (K = 3, the input transform) or to the per-point features
//! (K = 64, the feature transform).
//!
//! Layers as in charlesq34/pointnet `models/transform_nets.py`: a shared MLP 64, 128, 1024 (each
//! with BatchNorm and ReLU), a max-pool over the points, FC 512 and 256 (BatchNorm, ReLU), then a
//! linear layer to the K*K entries whose weight starts at zero and whose bias is the flattened
//! identity, so a fresh T-Net returns the identity for any input.

use burn::module::Param;
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::blocks::{DenseBn, PointBn};

/// A T-Net for `k`-channel point features.
#[derive(Module, Debug)]
pub struct TNet {
    pub conv1: PointBn,
    pub conv2: PointBn,
    pub conv3: PointBn,
    pub fc1: DenseBn,
    pub fc2: DenseBn,
    /// `256 -> k * k`, zero weight and identity bias at initialisation.
    pub transform: Linear,
    /// K: the matrix is `k x k`.
    pub k: usize,
}

impl TNet {
    pub fn new(k: usize, device: &Device) -> Self {
        let mut transform = LinearConfig::new(256, k * k)
            .with_initializer(Initializer::Zeros)
            .init(device);
        let identity: Tensor<2> = Tensor::eye(k, device);
        transform.bias = Some(Param::from_tensor(identity.reshape([k * k])));
        TNet {
            conv1: PointBn::new(k, 64, device),
            conv2: PointBn::new(64, 128, device),
            conv3: PointBn::new(128, 1024, device),
            fc1: DenseBn::new(1024, 512, true, device),
            fc2: DenseBn::new(512, 256, true, device),
            transform,
            k,
        }
    }

    /// `[B, K, N] -> [B, K, K]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, _, _] = x.dims();
        let x = relu(self.conv1.forward(x));
        let x = relu(self.conv2.forward(x));
        let x = relu(self.conv3.forward(x));
        let [_, c, _] = x.dims();
        let x = x.max_dim(2).reshape([b, c]);
        let x = relu(self.fc1.forward(x));
        let x = relu(self.fc2.forward(x));
        self.transform.forward(x).reshape([b, self.k, self.k])
    }
}

/// PointNet applies a transform `A` to row vectors (`x A` in the TF code, on `[B, N, K]`); on
/// channels-first features `[B, K, N]` that is `A^T x`.
pub fn apply_transform(transform: Tensor<3>, x: Tensor<3>) -> Tensor<3> {
    transform.swap_dims(1, 2).matmul(x)
}

/// The feature-transform regulariser `0.001 * ||I - A A^T||_F^2`, averaged over the batch, for
/// `A [B, K, K]`; shape `[1]`.
///
/// The TF original adds `0.001 * tf.nn.l2_loss(A A^T - I)`, which is half the squared norm
/// summed over the batch (B/2 times this); the popular PyTorch port uses the unsquared norm.
/// This follows the squared norm, averaged so the weight does not depend on the batch size.
pub fn feature_transform_regulariser(transform: &Tensor<3>) -> Tensor<1> {
    let [b, k, _] = transform.dims();
    let a = transform.clone();
    let identity: Tensor<2> = Tensor::eye(k, &a.device());
    let diff = a.clone().matmul(a.swap_dims(1, 2)) - identity.reshape([1, k, k]);
    diff.square()
        .reshape([b, k * k])
        .sum_dim(1)
        .mean()
        .mul_scalar(0.001)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Distribution, Tolerance};

    #[test]
    fn a_fresh_tnet_returns_the_identity_for_any_input() {
        for (device, k) in [(Device::flex(), 3), (Device::flex().autodiff(), 5)] {
            let _rng = crate::device_rng::seeded(&device, 7);
            let net = TNet::new(k, &device);
            let x = Tensor::<3>::random([2, k, 16], Distribution::Normal(0.0, 3.0), &device);
            let a = net.forward(x);
            let eye: Tensor<2> = Tensor::eye(k, &device);
            let expected = eye.reshape([1, k, k]).expand([2, k, k]);
            a.into_data()
                .assert_approx_eq::<f32>(&expected.into_data(), Tolerance::absolute(1e-7));
        }
    }

    #[test]
    fn apply_transform_multiplies_row_vectors_as_the_tf_code() {
        let device = Device::flex();
        // One point (1, 2) and A = [[0, 1], [3, 0]]: (1, 2) A = (6, 1).
        let a = Tensor::<3>::from_data([[[0.0, 1.0], [3.0, 0.0]]], &device);
        let x = Tensor::<3>::from_data([[[1.0], [2.0]]], &device);
        let y = apply_transform(a, x).into_data();
        y.assert_eq(&TensorData::from([[[6.0f32], [1.0]]]), false);
    }

    #[test]
    fn regulariser_is_a_thousandth_of_the_squared_deviation_from_orthogonal() {
        let device = Device::flex();
        // I is orthogonal (0); for 2I, A A^T - I = 3I, whose squared norm is 9 * 2 = 18. The batch
        // mean of (0, 18) is 9, times 0.001.
        let a = Tensor::<3>::from_data(
            [[[1.0, 0.0], [0.0, 1.0]], [[2.0, 0.0], [0.0, 2.0]]],
            &device,
        );
        let r = feature_transform_regulariser(&a).into_scalar::<f32>();
        assert!((r - 0.009).abs() < 1e-7, "{r}");
    }
}
