//! One unit of training work, as a function of the networks and the device it runs on: the
//! gradient of an estimator batch, the gradient of one refiner sample over its refinement
//! iterations, and the frozen estimate both the refiner and validation start from. Nothing
//! here holds state, so one unit runs the same on the main device or on a replica.

use burn::optim::{GradientsAccumulator, GradientsParams};
use burn::prelude::*;
use pam_infer::model::{PoseNet, PoseOutput, PoseRefineNet};

use crate::data::{PoseSample, PoseTensors, stack_tensors};
use crate::loss::{EstimatorLoss, estimator_loss, refiner_loss};

/// What one sample gave: the loss and the distance of its most confident hypothesis (after
/// the refinement iterations in the refiner phase), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleStats {
    pub loss: f64,
    pub distance_m: f64,
}

/// The loss settings a unit needs (the schedule's `w`, the config's weights).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LossSettings {
    pub w: f64,
    pub centroid_weight: f64,
    pub refine_iterations: usize,
}

/// What [`frozen_estimate`] gives the refiner and validation (no autodiff).
pub(crate) struct FrozenEstimate {
    pub loss: EstimatorLoss,
    pub embedding: Tensor<3>,
    pub class: Tensor<1, Int>,
    pub model_points: Tensor<3>,
}

pub(crate) fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

/// Samples of one crop size through `estimator` on `device` (autodiff): the gradient of the sum
/// of their losses and each sample's stats.
pub(crate) fn estimator_unit(
    estimator: &PoseNet,
    samples: &[PoseSample],
    device: &Device,
    s: LossSettings,
) -> (GradientsParams, Vec<SampleStats>) {
    let t = stack_tensors(samples, device);
    let out = estimator.forward(
        t.image.clone(),
        t.points.clone(),
        t.choose.clone(),
        t.class.clone(),
    );
    let (loss, stats) = batch_loss(&out, &t, samples, s.w, s.centroid_weight);
    (
        GradientsParams::from_grads(loss.backward(), estimator),
        stats,
    )
}

/// One sample's refinement iterations through `refiner` on `device` (autodiff), from the
/// frozen `estimator`'s best hypothesis, one backward per iteration: the summed gradient and
/// the last iteration's stats.
pub(crate) fn refiner_unit(
    estimator: &PoseNet,
    refiner: &PoseRefineNet,
    sample: &PoseSample,
    device: &Device,
    s: LossSettings,
) -> (GradientsParams, SampleStats) {
    let e = frozen_estimate(estimator, sample, device, s.w);
    let ad = |x: Tensor<3>| x.autodiff();
    let emb = ad(e.embedding);
    let class = e.class.autodiff();
    let model_points = ad(e.model_points);
    let l = e.loss;
    let (mut points, mut target) = (ad(l.new_points), ad(l.new_target));
    let mut last = SampleStats {
        loss: 0.0,
        distance_m: scalar(l.distance_m),
    };
    let mut grads = GradientsAccumulator::<PoseRefineNet>::new();
    for _ in 0..s.refine_iterations {
        let (q, tr) = refiner.forward(points.clone(), emb.clone(), class.clone());
        let r = refiner_loss(
            q,
            tr,
            model_points.clone(),
            target,
            points,
            sample.symmetric,
        );
        let d = scalar(r.loss.clone());
        last = SampleStats {
            loss: d,
            distance_m: d,
        };
        grads.accumulate(
            refiner,
            GradientsParams::from_grads(r.loss.backward(), refiner),
        );
        points = r.new_points;
        target = r.new_target;
    }
    (grads.grads(), last)
}

/// The estimator without autodiff and in eval mode (no dropout) on one sample, with its loss.
/// `device` is the estimator's (autodiff) device.
pub(crate) fn frozen_estimate(
    estimator: &PoseNet,
    sample: &PoseSample,
    device: &Device,
    w: f64,
) -> FrozenEstimate {
    let t = sample.tensors(&device.clone().inner());
    let out = estimator
        .valid()
        .forward(t.image, t.points.clone(), t.choose, t.class.clone());
    let loss = estimator_loss(
        &out,
        t.points,
        t.model_points.clone(),
        t.target,
        w,
        sample.symmetric,
    );
    FrozenEstimate {
        loss,
        embedding: out.embedding,
        class: t.class,
        model_points: t.model_points,
    }
}

/// The sum over the batch of each sample's estimator loss (plus `centroid_weight` times its
/// centroid term), `[1]`, and each sample's stats.
pub(crate) fn batch_loss(
    out: &PoseOutput,
    t: &PoseTensors,
    samples: &[PoseSample],
    w: f64,
    centroid_weight: f64,
) -> (Tensor<1>, Vec<SampleStats>) {
    let mut total: Option<Tensor<1>> = None;
    let mut stats = Vec::with_capacity(samples.len());
    for (i, sample) in samples.iter().enumerate() {
        let row = |x: &Tensor<3>| x.clone().slice(i..i + 1);
        let l = estimator_loss(
            &out.item(i),
            row(&t.points),
            row(&t.model_points),
            row(&t.target),
            w,
            sample.symmetric,
        );
        let loss = if centroid_weight > 0.0 {
            l.loss + l.centroid_m * centroid_weight
        } else {
            l.loss
        };
        stats.push(SampleStats {
            loss: scalar(loss.clone()),
            distance_m: scalar(l.distance_m),
        });
        total = Some(match total {
            Some(sum) => sum + loss,
            None => loss,
        });
    }
    (total.expect("batch_loss: no samples"), stats)
}
