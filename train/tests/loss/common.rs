//! Seeded test samples (a plausible object, pose, cloud and network outputs, in metres) and
//! the glue between host vectors and the losses' tensors.

use burn::prelude::*;
use pam_infer::model::PoseOutput;
use pam_train::loss::{EstimatorLoss, RefinerLoss, estimator_loss, refiner_loss};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::reference::{self, V3};

/// One estimator sample, as the f32 values the network would hold.
#[derive(Debug, Clone)]
pub struct Sample {
    pub n: usize,
    pub m: usize,
    /// `[N, 4]` unnormalised (w, x, y, z).
    pub rotation: Vec<f32>,
    /// `[N, 3]` metres, offsets from the points.
    pub translation: Vec<f32>,
    /// `[N]` in (0, 1).
    pub confidence: Vec<f32>,
    /// `[N, 3]` camera frame.
    pub points: Vec<f32>,
    /// `[M, 3]` object frame.
    pub model: Vec<f32>,
    /// `[M, 3]` `R_gt m + t_gt`.
    pub target: Vec<f32>,
}

impl Sample {
    /// An object of about 12 cm at 0.7 m, a cloud of noisy target points and per-point
    /// hypotheses scattered around the truth (rotations up to tens of degrees off, 1 cm
    /// translation noise), all from `seed`.
    pub fn random(seed: u64, n: usize, m: usize) -> Sample {
        Sample::with_rotation_noise(seed, n, m, 0.3)
    }

    /// As [`Sample::random`], with each quaternion component off by up to `noise` (0.3: tens
    /// of degrees; 2: nearly any rotation).
    pub fn with_rotation_noise(seed: u64, n: usize, m: usize, noise: f64) -> Sample {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut uniform = |lo: f64, hi: f64| rng.random_range(lo..hi);
        let model: Vec<V3> = (0..m)
            .map(|_| [0; 3].map(|_| uniform(-0.06, 0.06)))
            .collect();
        let q_gt = [0; 4].map(|_| uniform(-1.0, 1.0));
        let r_gt = reference::rotation(q_gt);
        let t_gt = [0.05, -0.03, 0.7];
        let target: Vec<V3> = model
            .iter()
            .map(|&p| reference::add(reference::apply(&r_gt, p), t_gt))
            .collect();
        let mut rotation = Vec::new();
        let mut translation = Vec::new();
        let mut confidence = Vec::new();
        let mut points = Vec::new();
        for i in 0..n {
            let jitter = [0; 3].map(|_| uniform(-0.004, 0.004));
            let p = reference::add(target[(i * 7) % m], jitter);
            points.extend(p);
            // Around q_gt, scaled: the loss must normalise.
            let scale = uniform(0.5, 2.0);
            rotation.extend(q_gt.map(|c| (c + uniform(-noise, noise)) * scale));
            translation.extend([0, 1, 2].map(|a| t_gt[a] - p[a] + uniform(-0.01, 0.01)));
            confidence.push(uniform(0.1, 0.9));
        }
        let f32s = |v: Vec<f64>| v.into_iter().map(|x| x as f32).collect::<Vec<f32>>();
        Sample {
            n,
            m,
            rotation: f32s(rotation),
            translation: f32s(translation),
            confidence: f32s(confidence),
            points: f32s(points),
            model: f32s(model.into_iter().flatten().collect()),
            target: f32s(target.into_iter().flatten().collect()),
        }
    }

    pub fn host_rotations(&self) -> Vec<[f64; 4]> {
        self.rotation
            .chunks_exact(4)
            .map(|q| [0, 1, 2, 3].map(|k| q[k] as f64))
            .collect()
    }

    pub fn host_confidences(&self) -> Vec<f64> {
        self.confidence.iter().map(|&c| c as f64).collect()
    }

    pub fn expected(&self, w: f64, symmetric: bool) -> reference::EstimatorExpected {
        let input = reference::EstimatorInput {
            rotations: self.host_rotations(),
            translations: rows(&self.translation),
            confidences: self.host_confidences(),
            points: rows(&self.points),
            model: rows(&self.model),
            target: rows(&self.target),
        };
        reference::estimator(&input, w, symmetric)
    }
}

/// `[P * 3]` -> P points in f64.
pub fn rows(flat: &[f32]) -> Vec<V3> {
    flat.chunks_exact(3)
        .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
        .collect()
}

pub fn tensor<const D: usize>(data: &[f32], shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(data.to_vec(), shape), device)
}

pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec_as::<f32>().unwrap()
}

pub fn ints(t: Tensor<1, Int>) -> Vec<i64> {
    t.into_data().iter::<i64>().collect()
}

/// The network-output leaves of an autodiff run, to read their gradients.
pub struct Leaves {
    pub rotation: Tensor<3>,
    pub translation: Tensor<3>,
    pub confidence: Tensor<3>,
}

/// The estimator loss of `sample`; with `Some(leaves)` filled on an autodiff device.
pub fn run_estimator(
    sample: &Sample,
    w: f64,
    symmetric: bool,
    device: &Device,
) -> (EstimatorLoss, Leaves) {
    let (n, m) = (sample.n, sample.m);
    let leaf = |data: &[f32], c: usize| {
        let t = tensor(data, [1, n, c], device);
        if device.is_autodiff() {
            t.require_grad()
        } else {
            t
        }
    };
    let leaves = Leaves {
        rotation: leaf(&sample.rotation, 4),
        translation: leaf(&sample.translation, 3),
        confidence: leaf(&sample.confidence, 1),
    };
    let out = PoseOutput {
        rotation: leaves.rotation.clone(),
        translation: leaves.translation.clone(),
        confidence: leaves.confidence.clone(),
        embedding: Tensor::zeros([1, 1, n], device),
    };
    let loss = estimator_loss(
        &out,
        tensor(&sample.points, [1, n, 3], device),
        tensor(&sample.model, [1, m, 3], device),
        tensor(&sample.target, [1, m, 3], device),
        w,
        symmetric,
    );
    (loss, leaves)
}

/// One refiner sample: its outputs and inputs.
#[derive(Debug, Clone)]
pub struct RefinerSample {
    pub q: [f32; 4],
    pub t: [f32; 3],
    pub model: Vec<f32>,
    pub target: Vec<f32>,
    pub points: Vec<f32>,
}

impl RefinerSample {
    /// The estimator sample's best hypothesis frame as the refiner sees it, with a small
    /// correction (a few degrees, a few millimetres) as the refiner's output.
    pub fn from_estimator(sample: &Sample, seed: u64) -> RefinerSample {
        let expected = sample.expected(0.015, false);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let flat = |v: Vec<V3>| v.into_iter().flatten().map(|x| x as f32).collect();
        RefinerSample {
            q: [1.0, 0.0, 0.0, 0.0].map(|c: f32| c + rng.random_range(-0.1..0.1)),
            t: [0.0f32; 3].map(|_| rng.random_range(-0.01..0.01)),
            model: sample.model.clone(),
            target: flat(expected.new_target),
            points: flat(expected.new_points),
        }
    }

    pub fn expected(&self, symmetric: bool) -> reference::RefinerExpected {
        reference::refiner(
            self.q.map(|c| c as f64),
            self.t.map(|c| c as f64),
            &rows(&self.model),
            &rows(&self.target),
            &rows(&self.points),
            symmetric,
        )
    }
}

/// The refiner loss of `sample`, with its (q, t) leaves.
pub fn run_refiner(
    sample: &RefinerSample,
    symmetric: bool,
    device: &Device,
) -> (RefinerLoss, Tensor<2>, Tensor<2>) {
    let grad = |t: Tensor<2>| {
        if device.is_autodiff() {
            t.require_grad()
        } else {
            t
        }
    };
    let q = grad(tensor(&sample.q, [1, 4], device));
    let t = grad(tensor(&sample.t, [1, 3], device));
    let m = sample.model.len() / 3;
    let n = sample.points.len() / 3;
    let loss = refiner_loss(
        q.clone(),
        t.clone(),
        tensor(&sample.model, [1, m, 3], device),
        tensor(&sample.target, [1, m, 3], device),
        tensor(&sample.points, [1, n, 3], device),
        symmetric,
    );
    (loss, q, t)
}

/// `|got - want| <= atol + rtol |want|` element-wise, naming the first failure.
pub fn assert_close(what: &str, got: &[f64], want: &[f64], atol: f64, rtol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths differ");
    for (k, (&g, &e)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - e).abs() <= atol + rtol * e.abs(),
            "{what}[{k}]: got {g}, expected {e} (atol {atol}, rtol {rtol})"
        );
    }
}

pub fn f64s(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

pub fn flat(points: &[V3]) -> Vec<f64> {
    points.iter().flatten().copied().collect()
}
