//! Training on wgpu against flex, from the same weights and the same samples: the CPU-sized
//! PAM estimator's step (loss, every gradient, the weights after a `FusedAdam` step), a
//! SegNet step, and data-parallel training on two devices against one. The wgpu device is `$PAM_TEST_BACKEND` when it names one (`wgpu:cpu` for
//! Mesa's lavapipe, as CI runs it), else `wgpu`; its adapter is printed. Without an adapter
//! the tests fail: a `--features wgpu` test run is a request to test the GPU path.
//!
//! The estimator's colour encoder has dropout, whose masks come from each backend's own
//! generator, so the pose step takes the embedding from the encoder in inference mode (as the
//! batch test in `pose::trainer` does) and compares the rest of the network, PAM included;
//! the SegNet step covers the convolutions' backward on wgpu.

use burn::module::{ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;
use burn::tensor::Gradients;
use image::{Rgb, RgbImage};
use pam_infer::model::PoseNetConfig;
use pam_infer::segmentation::LabelMap;
use pam_infer::weights::named::{HostTensor, collect, copy_onto};

use crate::bench::synthetic_batch as samples;
use crate::data::stack_tensors;
use crate::pose::steps::batch_loss;
use crate::seg::config::SegTrainingConfig;
use crate::seg::data::SegSample;
use crate::seg::trainer::SegTrainer;

use pam_infer::backend::test_wgpu_device as wgpu_device;

/// `a` and `b` agree within `tolerance` times the largest magnitude of `a`.
fn assert_close(what: &str, a: &[f32], b: &[f32], tolerance: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = a.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tolerance * scale,
            "{what}[{k}]: flex {x}, wgpu {y} (scale {scale}, tolerance {tolerance})"
        );
    }
}

/// Every float parameter's gradient in visiting order (`None` where it has none).
struct GradientList<'a> {
    grads: &'a Gradients,
    out: Vec<Option<Vec<f32>>>,
}

impl ModuleVisitor for GradientList<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let grad = param.val().grad(self.grads).map(|g| {
            g.into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .expect("f32 gradient")
        });
        self.out.push(grad);
    }
}

/// What one estimator step gave on one device.
struct PoseStep {
    loss: f32,
    grads: Vec<Option<Vec<f32>>>,
    before: Vec<(String, HostTensor)>,
    after: Vec<(String, HostTensor)>,
}

/// DenseFusion's learning rate.
const LEARNING_RATE: f64 = 1e-4;

/// One estimator step on `dev` from the weights of `init`: the colour embedding from the
/// encoder in inference mode, the point network, PAM and the heads under autodiff, the loss
/// of three samples (one symmetric), its gradients and one `FusedAdam` step.
fn pose_step(config: &PoseNetConfig, init: &pam_infer::model::PoseNet, dev: &Device) -> PoseStep {
    let net = copy_onto(init, config.init(dev)).unwrap().train();
    let s = samples(config);
    let frozen = net.valid();
    let t_inner = stack_tensors(&s, &dev.clone().inner());
    let embedding = frozen.embed(t_inner.image, t_inner.choose).autodiff();
    let t = stack_tensors(&s, dev);
    let out = net.estimate(t.points.clone(), embedding, t.class.clone());
    let (loss, _) = batch_loss(&out, &t, &s, 0.015, 1.0);
    let value = loss.clone().detach().into_scalar::<f32>();
    let raw = loss.backward();
    let mut list = GradientList {
        grads: &raw,
        out: Vec::new(),
    };
    net.visit(&mut list);
    let grads = list.out;
    let params = GradientsParams::from_grads(raw, &net);
    let before = collect(&net, true);
    let stepped = crate::optim::adam(1e-8).step(LEARNING_RATE, net, params);
    PoseStep {
        loss: value,
        grads,
        before,
        after: collect(&stepped, true),
    }
}

/// Both steps from the same weights, their losses compared.
fn both_steps(config: &PoseNetConfig) -> (PoseStep, PoseStep) {
    let gpu = wgpu_device().autodiff();
    let flex = Device::flex().autodiff();
    let _rng = pam_infer::device_rng::seeded(&flex, 3);
    let init = config.init(&flex);
    let a = pose_step(config, &init, &flex);
    let b = pose_step(config, &init, &gpu);
    assert!(
        ((a.loss - b.loss) / a.loss).abs() <= 1e-4,
        "loss: flex {}, wgpu {}",
        a.loss,
        b.loss
    );
    assert_eq!(a.grads.len(), b.grads.len());
    (a, b)
}

/// The base network (DenseFusion's point network and heads, no PAM): every gradient within
/// 1e-3 of its tensor's largest, and every weight after the Adam step alike.
#[test]
fn the_base_estimator_step_on_wgpu_matches_flex() {
    let config = PoseNetConfig::cpu(24, 2)
        .with_crop_scale(1.0)
        .with_sites(Vec::new());
    let (a, b) = both_steps(&config);
    let mut compared = 0;
    for (k, (ga, gb)) in a.grads.iter().zip(&b.grads).enumerate() {
        let name = &a.before[k].0;
        match (ga, gb) {
            (Some(ga), Some(gb)) => {
                assert_close(&format!("gradient of {name}"), ga, gb, 1e-3);
                compared += 1;
            }
            (None, None) => {}
            _ => panic!("{name}: a gradient on one backend only"),
        }
    }
    assert!(compared >= 30, "only {compared} parameters have gradients");

    // Adam's first step moves each weight by about the learning rate times the sign of its
    // gradient, so a weight whose gradient is near zero may move either way; where the
    // gradient is clearly not zero both backends move it alike.
    let lr = LEARNING_RATE as f32;
    for (k, ((name, p0), (_, pa))) in a.before.iter().zip(&a.after).enumerate() {
        let pb = &b.after[k].1;
        let g = a.grads[k].as_deref();
        let g_scale = g.map_or(0.0, |g| g.iter().fold(0.0f32, |m, x| m.max(x.abs())));
        for i in 0..p0.data.len() {
            let (da, db) = (pa.data[i] - p0.data[i], pb.data[i] - p0.data[i]);
            let clear = g.is_some_and(|g| g[i].abs() > 1e-2 * g_scale);
            let tolerance = if clear { 1e-2 * lr } else { 2.0 * lr + 1e-6 };
            assert!(
                (da - db).abs() <= tolerance,
                "{name}[{i}] after the step: flex moved {da}, wgpu {db}"
            );
        }
    }
}

/// The CPU-sized PAM network. Its gradients are ill-conditioned at initialisation: the
/// BatchNorms inside the attention paths normalise channels of small variance over few
/// points, so rounding anywhere grows by orders of magnitude on the way back. Flex itself,
/// given the points with their x scaled by 1 + 1.2e-7, moves PAM's gradients by up to 2.5 %
/// of their largest element, and wgpu's other summation order by up to 16 %. Each gradient
/// is compared as a direction and a length instead: the same direction to a cosine of 0.98
/// and the same norm to 10 % (measured: cosine >= 0.991, norms within 6 %). The biases in
/// front of a BatchNorm, whose gradient is zero but for rounding, are left out.
#[test]
fn the_pam_estimator_step_on_wgpu_matches_flex() {
    let config = PoseNetConfig::cpu(24, 2).with_crop_scale(1.0);
    assert!(!config.sites.is_empty(), "the CPU-sized network has PAM");
    let (a, b) = both_steps(&config);
    let norm = |g: &[f32]| g.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
    let largest = a
        .grads
        .iter()
        .flatten()
        .map(|g| norm(g))
        .fold(0.0, f64::max);
    let mut compared = 0;
    for (k, (ga, gb)) in a.grads.iter().zip(&b.grads).enumerate() {
        let name = &a.before[k].0;
        let (ga, gb) = match (ga, gb) {
            (Some(ga), Some(gb)) => (ga, gb),
            (None, None) => continue,
            _ => panic!("{name}: a gradient on one backend only"),
        };
        let (na, nb) = (norm(ga), norm(gb));
        if na < 1e-4 * largest {
            continue;
        }
        let dot: f64 = ga
            .iter()
            .zip(gb)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum();
        let cosine = dot / (na * nb);
        assert!(cosine >= 0.98, "gradient of {name}: cosine {cosine}");
        assert!(
            (nb / na - 1.0).abs() <= 0.1,
            "gradient of {name}: norms {na} and {nb}"
        );
        compared += 1;
    }
    assert!(compared >= 100, "only {compared} parameters have gradients");
}

/// A 48x40 image whose labels are coloured blocks, so that the step has something to learn.
fn seg_sample(shift: u32) -> SegSample {
    let (w, h) = (48u32, 40u32);
    let label = |u: u32, v: u32| (((u + shift) / 16 + v / 20) % 3) as u8;
    let labels: Vec<u8> = (0..h)
        .flat_map(|v| (0..w).map(move |u| label(u, v)))
        .collect();
    let rgb = RgbImage::from_fn(w, h, |u, v| {
        let l = label(u, v);
        Rgb([l * 90, ((u * 5 + v * 3) % 256) as u8, 200 - l * 60])
    });
    SegSample::new(rgb, LabelMap::new(w, h, labels).unwrap()).unwrap()
}

#[test]
fn a_segnet_step_on_wgpu_matches_flex() {
    // The initialisations and the dropout masks draw from the process's generators, which the
    // other tests seed: without the lock these draws land between another test's seed and its
    // own draws.
    let _rng = pam_infer::device_rng::lock();
    let gpu = wgpu_device();
    let config = SegTrainingConfig::quick(2);
    let flex_trainer = SegTrainer::new(&config, 5, &Device::flex());
    let dir = tempfile::tempdir().unwrap();
    flex_trainer.save(dir.path()).unwrap();
    let mut trainers = [
        SegTrainer::load(&config, dir.path(), &Device::flex()).unwrap(),
        SegTrainer::load(&config, dir.path(), &gpu).unwrap(),
    ];
    let samples = [seg_sample(0), seg_sample(7)];

    // The forward pass in inference mode, then one training step.
    let image = crate::seg::data::to_batches(&samples[..1], &Device::flex())
        .remove(0)
        .images;
    let logits: Vec<Vec<f32>> = trainers
        .iter()
        .map(|t| {
            let x = image.clone().to_device(&t.device().clone().inner());
            let y = t.model().valid().forward(x);
            y.into_data().try_to_vec::<f32>().unwrap()
        })
        .collect();
    assert_close("SegNet logits", &logits[0], &logits[1], 1e-4);

    let stats: Vec<_> = trainers
        .iter_mut()
        .map(|t| t.step(&samples, 1e-3))
        .collect();
    let (la, lb) = (stats[0].loss_sum, stats[1].loss_sum);
    assert!(((la - lb) / la).abs() <= 1e-4, "loss: flex {la}, wgpu {lb}");
    // A pixel whose two best classes are within rounding may flip.
    let (ca, cb) = (stats[0].correct as f64, stats[1].correct as f64);
    assert!(
        (ca - cb).abs() <= 0.005 * stats[0].samples as f64,
        "pixels classified right: flex {ca}, wgpu {cb}"
    );
    let after: Vec<_> = trainers.iter().map(|t| collect(t.model(), true)).collect();
    let lr = config.learning_rate as f32;
    for ((name, a), (_, b)) in after[0].iter().zip(&after[1]) {
        for (i, (x, y)) in a.data.iter().zip(&b.data).enumerate() {
            assert!(
                (x - y).abs() <= 2.0 * lr + 1e-4 * x.abs().max(1.0),
                "{name}[{i}] after the step: flex {x}, wgpu {y}"
            );
        }
    }
}

/// The flex-only convolution backward is not taken on wgpu: burn's own ops run there.
#[test]
fn wgpu_tensors_take_burns_own_convolution() {
    let x = Tensor::<4>::zeros([1, 2, 3, 3], &wgpu_device().autodiff());
    assert!(!pam_infer::kernels::conv_grad::on_autodiff_flex(&x));
}

/// Every float parameter's entry in `grads` in visiting order (`None` where it has none).
struct ParamsGradients<'a> {
    grads: &'a GradientsParams,
    out: Vec<Option<Vec<f32>>>,
}

impl ModuleVisitor for ParamsGradients<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let grad = self.grads.get::<D>(param.id).map(|g| {
            g.into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .expect("f32 gradient")
        });
        self.out.push(grad);
    }
}

/// The base estimator's gradient summed over three batches on `devices`, data-parallel.
fn data_parallel_gradient(devices: Vec<Device>) -> Vec<Option<Vec<f32>>> {
    let net = PoseNetConfig::cpu(24, 2)
        .with_crop_scale(1.0)
        .with_sites(Vec::new());
    let s = samples(&net);
    let config = crate::pose::PoseTrainingConfig::new(
        "test".into(),
        net.clone(),
        net.matching_refiner(),
        crate::data::SampleOptions {
            num_points: 24,
            num_model_points: 30,
            crop_scale: 1.0,
            ..crate::data::SampleOptions::ycb()
        },
    )
    .with_accumulation(100);
    // The initialisation draws from the process's generator, which other tests share.
    let _rng = pam_infer::device_rng::lock();
    let mut trainer = crate::pose::PoseTrainer::on_devices(config, devices).unwrap();
    trainer.seed_epoch(1);
    let units: Vec<&[crate::data::PoseSample]> = (0..3).map(|i| &s[i..i + 1]).collect();
    trainer.train_batches(&units);
    let grads = trainer.take_estimator_grads();
    let estimator = trainer.estimator();
    let mut list = ParamsGradients {
        grads: &grads,
        out: Vec::new(),
    };
    estimator.visit(&mut list);
    list.out
}

/// Training data-parallel on two devices, the wgpu device under test and a second one
/// (wgpu's default adapter, a second lavapipe device in CI; flex where the device under
/// test is that default), sums the same gradient as the wgpu device alone: every parameter's
/// within 1e-3 of its tensor's largest element.
#[test]
fn data_parallel_training_on_two_devices_sums_one_devices_gradient() {
    use burn::tensor::DeviceKind;
    let first = wgpu_device().autodiff();
    let default = Device::wgpu(DeviceKind::DefaultDevice).autodiff();
    let second = if first == default {
        Device::flex().autodiff()
    } else {
        default
    };
    eprintln!("data-parallel on {first:?} and {second:?}");
    let one = data_parallel_gradient(vec![first.clone()]);
    let two = data_parallel_gradient(vec![first, second]);
    assert_eq!(one.len(), two.len());
    let mut compared = 0;
    let mut worst = 0.0f32;
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        match (a, b) {
            (Some(a), Some(b)) => {
                assert_close(&format!("gradient {k}"), a, b, 1e-3);
                let scale = a.iter().fold(0.0f32, |m, x| m.max(x.abs()));
                let diff = a
                    .iter()
                    .zip(b)
                    .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
                worst = worst.max(diff / scale.max(f32::MIN_POSITIVE));
                compared += 1;
            }
            (None, None) => {}
            _ => panic!("gradient {k}: on one run only"),
        }
    }
    assert!(compared >= 30, "only {compared} parameters have gradients");
    eprintln!("largest difference: {worst:e} of a tensor's largest element");
}
