//! The point branch's options: with `centre_points`, moving the whole cloud changes no
//! prediction (the offsets `t_i` are relative to each point); without it, it does. With
//! `offsets_from_centroid`, every hypothesis is the centroid plus the head's output.

use burn::prelude::*;
use burn::tensor::Distribution;
use pam_infer::model::{PoseNet, PoseNetConfig, PoseOutput};

const N: usize = 40;
const EMBEDDING: usize = 32;

fn outputs(net: &PoseNet, points: &Tensor<3>, emb: &Tensor<3>, dev: &Device) -> Vec<Vec<f32>> {
    let obj = Tensor::<1, Int>::from_data([1], dev);
    let PoseOutput {
        rotation,
        translation,
        confidence,
        ..
    } = net.estimate(points.clone(), emb.clone(), obj);
    [rotation, translation, confidence]
        .into_iter()
        .map(|t| t.into_data().try_to_vec::<f32>().unwrap())
        .collect()
}

fn largest_difference(a: &[Vec<f32>], b: &[Vec<f32>]) -> f32 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Predictions for a cloud and for the same cloud 0.3 m further away and 0.1 m to the side.
fn shifted_pair(config: PoseNetConfig) -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let _rng = pam_infer::device_rng::lock();
    let dev = Device::default();
    dev.seed(7);
    let net = config.init(&dev);
    let points = Tensor::<3>::random([1, N, 3], Distribution::Uniform(-0.05, 0.05), &dev)
        + Tensor::<1>::from_floats([0.0, 0.0, 0.7], &dev).reshape([1, 1, 3]);
    let emb = Tensor::<3>::random([1, EMBEDDING, N], Distribution::Normal(0.0, 1.0), &dev);
    let shift = Tensor::<1>::from_floats([0.1, 0.0, 0.3], &dev).reshape([1, 1, 3]);
    let here = outputs(&net, &points, &emb, &dev);
    let there = outputs(&net, &(points + shift), &emb, &dev);
    (here, there)
}

#[test]
fn centred_input_predicts_the_same_offsets_wherever_the_cloud_is() {
    let cpu = PoseNetConfig::cpu(N, 2);
    let (here, there) = shifted_pair(cpu.clone().with_centre_points(true));
    assert!(largest_difference(&here, &there) < 1e-4);
    let scaled = cpu
        .clone()
        .with_centre_points(true)
        .with_point_input_scale(10.0);
    let (here, there) = shifted_pair(scaled.clone());
    assert!(largest_difference(&here, &there) < 1e-4);
    let (here, there) = shifted_pair(scaled.with_offsets_from_centroid(true));
    assert!(largest_difference(&here, &there) < 1e-4);
    // DenseFusion's raw camera-frame input sees the move.
    let (here, there) = shifted_pair(cpu);
    assert!(largest_difference(&here, &there) > 1e-3);
}

#[test]
fn a_zero_input_scale_is_refused_by_name() {
    let err = PoseNetConfig::cpu(N, 2)
        .with_point_input_scale(0.0)
        .validate()
        .unwrap_err();
    assert!(err.contains("point_input_scale"), "{err}");
}

#[test]
fn offsets_from_the_centroid_place_every_hypothesis_at_the_centroid_plus_the_head() {
    let _rng = pam_infer::device_rng::lock();
    let dev = Device::default();
    dev.seed(11);
    let mut net = PoseNetConfig::cpu(N, 2)
        .with_centre_points(true)
        .with_offsets_from_centroid(true)
        .init(&dev);
    let points = Tensor::<3>::random([1, N, 3], Distribution::Uniform(-0.05, 0.05), &dev)
        + Tensor::<1>::from_floats([0.1, -0.1, 0.8], &dev).reshape([1, 1, 3]);
    let emb = Tensor::<3>::random([1, EMBEDDING, N], Distribution::Normal(0.0, 1.0), &dev);
    let obj = Tensor::<1, Int>::from_data([0], &dev);
    let hypotheses = points.clone()
        + net
            .estimate(points.clone(), emb.clone(), obj.clone())
            .translation;
    // The same weights without the option give the head's raw output.
    net.offsets_from_centroid = false;
    let head = net.estimate(points.clone(), emb, obj).translation;
    let expected = points.mean_dim(1) + head;
    let a = hypotheses.into_data().try_to_vec::<f32>().unwrap();
    let b = expected.into_data().try_to_vec::<f32>().unwrap();
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    assert!(worst < 1e-5, "largest difference {worst} m");
}
