//! `PoseEstimator`: a loaded weights folder and `estimate(frame, objects)`.
//!
//! Per object: mask or box -> DenseFusion crop -> N points of valid depth in the mask ->
//! estimator -> the most confident point's pose -> K refinement iterations. Objects of one frame
//! share one forward pass where they can: the colour encoder runs once per group of equal crop
//! sizes, the point network and the refiner once for all objects. An object that cannot be
//! estimated is reported with its reason; the frame never fails as a whole.

use std::time::Instant;

use burn::prelude::*;
use image::RgbImage;
use image::imageops::{FilterType, crop_imm, resize};
use scenes::Pose;

use super::crop::{PixelBox, densefusion_crop};
use super::frame::{ObjectHint, RgbdFrame};
use super::normalise::normalised_crop;
use super::outcome::NotEstimated;
use super::points::{PointSample, sample_points};
use crate::error::Result;
use crate::poses::{MetricPose, best_hypotheses, refine};
use crate::segmentation::{InstanceOptions, LabelMap, segment, split_instances};
use crate::weights::Weights;

/// One object to estimate in a frame.
///
/// Without a hint, the weights' segmentation network finds the object (its label is the class
/// index plus one); the mask's tight box starts the crop, where DenseFusion's LineMod script
/// takes the bounding rectangle of the largest contour. A single unhinted request of an object
/// takes the whole region of its class. Several unhinted requests of one object (a frame with
/// repeated objects) take its instance regions ([`split_instances`] with the default
/// thresholds), largest first: the k-th request the k-th largest region, and a request beyond
/// the regions found is not detected.
#[derive(Debug, Clone)]
pub struct ObjectRequest {
    /// BOP object id (must be in the weights' card).
    pub obj_id: u32,
    /// Where it is; `None` asks the segmentation network.
    pub hint: Option<ObjectHint>,
}

/// A pose found for one object.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimated {
    /// Model-to-camera pose, translation in millimetres.
    pub pose: Pose,
    /// The estimator's confidence of the chosen point, in (0, 1).
    pub confidence: f64,
    /// Refinement iterations applied.
    pub iterations: usize,
    /// Pose after the estimator alone (before refinement), millimetres.
    pub initial_pose: Pose,
}

/// The outcome for one requested object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectEstimate {
    pub obj_id: u32,
    pub result: std::result::Result<Estimated, NotEstimated>,
    /// Wall time of the whole frame's estimation in seconds (BOP reports one time per image).
    pub time_s: f64,
}

/// Options of the pipeline.
#[derive(Debug, Clone, Default)]
pub struct EstimatorOptions {
    /// Refinement iterations; `None` uses the card's default (no refiner: 0).
    pub refine_iterations: Option<usize>,
    /// Seed of the point subsampling (combined with the object id).
    pub seed: u64,
}

/// The fixed-weight pose pipeline.
#[derive(Debug)]
pub struct PoseEstimator {
    pub weights: Weights,
    pub device: Device,
    pub options: EstimatorOptions,
}

/// An object whose inputs are ready for the networks.
struct Prepared {
    index: usize,
    class: usize,
    sample: PointSample,
    /// Network-resolution crop, CHW.
    image: Vec<f32>,
    image_hw: [usize; 2],
    /// `choose` at the network's resolution.
    choose: Vec<i32>,
}

/// The sampling seed of an object: from the run seed, its id and how many earlier requests had
/// the same id, so that an object's points do not depend on the other objects of the request.
fn seed_for(seed: u64, obj_id: u32, instance: usize) -> u64 {
    seed ^ (u64::from(obj_id) << 32) ^ instance as u64
}

impl PoseEstimator {
    /// Loads a weights folder onto `device`.
    pub fn load(dir: &std::path::Path, device: Device) -> Result<Self> {
        let mut weights = Weights::load(dir, &device)?;
        weights.estimator = weights.estimator.for_inference();
        Ok(PoseEstimator {
            weights,
            device,
            options: EstimatorOptions::default(),
        })
    }

    pub fn with_options(mut self, options: EstimatorOptions) -> Self {
        self.options = options;
        self
    }

    fn iterations(&self) -> usize {
        if self.weights.refiner.is_none() {
            return 0;
        }
        self.options
            .refine_iterations
            .unwrap_or(self.weights.card.refine_iterations)
    }

    fn prepare(
        &self,
        frame: &RgbdFrame,
        index: usize,
        instance: usize,
        request: &ObjectRequest,
        instance_hint: Option<&std::result::Result<ObjectHint, NotEstimated>>,
        labels: Option<&LabelMap>,
    ) -> std::result::Result<Prepared, NotEstimated> {
        let card = &self.weights.card;
        let class = card.class_of(request.obj_id).ok_or_else(|| {
            NotEstimated::InvalidInput(format!(
                "object {} is not one of the weights' objects {:?}",
                request.obj_id,
                card.objects.iter().map(|o| o.obj_id).collect::<Vec<_>>()
            ))
        })?;
        let segmented;
        let hint = match (&request.hint, instance_hint, labels) {
            (Some(hint), _, _) => hint,
            (None, Some(Ok(hint)), _) => hint,
            (None, Some(Err(reason)), _) => return Err(reason.clone()),
            (None, None, Some(labels)) => {
                segmented = ObjectHint::Mask(labels.mask_of(class as u8 + 1));
                if segmented.tight_box().is_none() {
                    return Err(NotEstimated::NotDetected(
                        "the segmentation network found no pixel of this object".into(),
                    ));
                }
                &segmented
            }
            (None, None, None) => {
                return Err(NotEstimated::NotDetected(
                    "no mask or box was given and these weights have no segmentation network"
                        .into(),
                ));
            }
        };
        hint.check_size(frame.width(), frame.height())
            .map_err(NotEstimated::InvalidInput)?;
        let tight = hint.tight_box().ok_or(NotEstimated::EmptyMask)?;
        let crop = densefusion_crop(tight, frame.width(), frame.height());
        let n = card.estimator.num_points;
        let seed = seed_for(self.options.seed, request.obj_id, instance);
        let sample = sample_points(frame, hint, crop, n, seed)?;
        let (image, image_hw, choose) =
            network_crop(frame.rgb(), crop, &sample, card.estimator.crop_scale)
                .map_err(|e| NotEstimated::InvalidInput(e.to_string()))?;
        Ok(Prepared {
            index,
            class,
            sample,
            image,
            image_hw,
            choose,
        })
    }

    /// Estimates every requested object of `frame`.
    pub fn estimate(&self, frame: &RgbdFrame, objects: &[ObjectRequest]) -> Vec<ObjectEstimate> {
        let start = Instant::now();
        let mut results: Vec<std::result::Result<Estimated, NotEstimated>> =
            vec![Err(NotEstimated::EmptyMask); objects.len()];
        // The segmentation runs once per frame, and only when an object has no hint.
        let labels = match &self.weights.segmentation {
            Some(net) if objects.iter().any(|o| o.hint.is_none()) => Some(segment(
                net,
                self.weights.segmentation_scale(),
                frame.rgb(),
                &self.device,
            )),
            _ => None,
        };
        let instance_hints = self.instance_hints(frame, objects, labels.as_ref());
        let mut ready = Vec::new();
        for (i, request) in objects.iter().enumerate() {
            let instance = objects[..i]
                .iter()
                .filter(|o| o.obj_id == request.obj_id)
                .count();
            let instance_hint = instance_hints[i].as_ref();
            match self.prepare(frame, i, instance, request, instance_hint, labels.as_ref()) {
                Ok(p) => ready.push(p),
                Err(reason) => results[i] = Err(reason),
            }
        }
        if !ready.is_empty() {
            for (i, result) in self.run_networks(&ready) {
                results[i] = result;
            }
        }
        let time_s = start.elapsed().as_secs_f64();
        objects
            .iter()
            .zip(results)
            .map(|(request, result)| ObjectEstimate {
                obj_id: request.obj_id,
                result,
                time_s,
            })
            .collect()
    }

    /// The instance region of each unhinted request whose object has several unhinted
    /// requests (see [`ObjectRequest`]); `None` where the request's own hint, or its class's
    /// whole region, applies.
    fn instance_hints(
        &self,
        frame: &RgbdFrame,
        objects: &[ObjectRequest],
        labels: Option<&LabelMap>,
    ) -> Vec<Option<std::result::Result<ObjectHint, NotEstimated>>> {
        let mut hints = vec![None; objects.len()];
        let Some(labels) = labels else {
            return hints;
        };
        let mut regions = None;
        for (i, request) in objects.iter().enumerate() {
            let same: Vec<usize> = (0..objects.len())
                .filter(|&j| objects[j].hint.is_none() && objects[j].obj_id == request.obj_id)
                .collect();
            // An unknown object is reported by `prepare`.
            let class = self.weights.card.class_of(request.obj_id);
            let (Some(k), true, Some(class)) =
                (same.iter().position(|&j| j == i), same.len() > 1, class)
            else {
                continue;
            };
            let regions = regions.get_or_insert_with(|| {
                split_instances(labels, Some(frame.depth_mm()), &InstanceOptions::default())
                    .expect("a frame's depth has one value per pixel")
            });
            let label = class as u8 + 1;
            let of_class: Vec<_> = regions.iter().filter(|r| r.class == label).collect();
            hints[i] = Some(match of_class.get(k) {
                Some(region) => Ok(ObjectHint::Mask(region.mask.clone())),
                None => Err(NotEstimated::NotDetected(format!(
                    "request {} of this object, but the segmentation network found {} instance \
                     regions of it",
                    k + 1,
                    of_class.len()
                ))),
            });
        }
        hints
    }

    /// The networks for all prepared objects; returns (request index, outcome).
    fn run_networks(
        &self,
        ready: &[Prepared],
    ) -> Vec<(usize, std::result::Result<Estimated, NotEstimated>)> {
        let device = &self.device;
        let est = &self.weights.estimator;
        let n = self.weights.card.estimator.num_points;
        // Colour embeddings, one encoder pass per crop size.
        let mut embeddings: Vec<Option<Tensor<3>>> = vec![None; ready.len()];
        let mut sizes: Vec<[usize; 2]> = ready.iter().map(|p| p.image_hw).collect();
        sizes.sort_unstable();
        sizes.dedup();
        for hw in sizes {
            let group: Vec<usize> = (0..ready.len())
                .filter(|&i| ready[i].image_hw == hw)
                .collect();
            let b = group.len();
            let image: Vec<f32> = group
                .iter()
                .flat_map(|&i| ready[i].image.iter().copied())
                .collect();
            let choose: Vec<i32> = group
                .iter()
                .flat_map(|&i| ready[i].choose.iter().copied())
                .collect();
            let image =
                Tensor::<4>::from_data(TensorData::new(image, [b, 3, hw[0], hw[1]]), device);
            let choose = Tensor::<2, Int>::from_data(TensorData::new(choose, [b, n]), device);
            let emb = est.embed(image, choose);
            for (j, &i) in group.iter().enumerate() {
                embeddings[i] = Some(emb.clone().slice(s![j..j + 1]));
            }
        }
        let b = ready.len();
        let emb = Tensor::cat(
            embeddings
                .into_iter()
                .map(|e| e.expect("every object embedded"))
                .collect(),
            0,
        );
        let points: Vec<f32> = ready
            .iter()
            .flat_map(|p| p.sample.points_m.iter().flatten().copied())
            .collect();
        let points = Tensor::<3>::from_data(TensorData::new(points, [b, n, 3]), device);
        let classes: Vec<i32> = ready.iter().map(|p| p.class as i32).collect();
        let obj = Tensor::<1, Int>::from_data(TensorData::new(classes, [b]), device);
        let out = est.estimate(points, emb, obj.clone());
        let clouds: Vec<&[[f32; 3]]> = ready.iter().map(|p| p.sample.points_m.as_slice()).collect();
        let initial = best_hypotheses(&out, &clouds);
        let iterations = self.iterations();
        let mut current: Vec<MetricPose> = initial.iter().map(|(p, _)| *p).collect();
        if let (Some(refiner), true) = (&self.weights.refiner, iterations > 0) {
            let history = refine(refiner, &clouds, out.embedding, obj, &current, iterations);
            if let Some(last) = history.last() {
                current = last.clone();
            }
        }
        ready
            .iter()
            .zip(initial.iter().zip(current))
            .map(|(p, ((initial, confidence), pose))| {
                let finite = pose.q.to_array().iter().all(|v| v.is_finite())
                    && pose.t_m.is_finite()
                    && confidence.is_finite();
                let result = if finite {
                    Ok(Estimated {
                        pose: pose.to_pose_mm(),
                        confidence: *confidence,
                        iterations,
                        initial_pose: initial.to_pose_mm(),
                    })
                } else {
                    Err(NotEstimated::NonFiniteOutput(format!(
                        "quaternion {:?}, translation {:?} m, confidence {confidence}",
                        pose.q.to_array(),
                        pose.t_m
                    )))
                };
                (p.index, result)
            })
            .collect()
    }
}

/// The colour crop at the network's resolution (CHW, normalised), its size `[h, w]`, and the
/// chosen pixels' indices at that resolution: `scale` is the estimator's `crop_scale` (the
/// crop is resized by it with a triangle filter, and each point reads the scaled pixel it
/// falls in). Training prepares its samples with the same function.
pub fn network_crop(
    rgb: &RgbImage,
    crop: PixelBox,
    sample: &PointSample,
    scale: f64,
) -> Result<(Vec<f32>, [usize; 2], Vec<i32>)> {
    let (h, w) = (crop.height() as usize, crop.width() as usize);
    if (scale - 1.0).abs() < 1e-12 {
        let image = normalised_crop(rgb, crop)?;
        let choose = sample.choose.iter().map(|&c| c as i32).collect();
        return Ok((image, [h, w], choose));
    }
    let (sh, sw) = (
        ((h as f64 * scale).round() as usize).max(1),
        ((w as f64 * scale).round() as usize).max(1),
    );
    let cropped = crop_imm(rgb, crop.cmin, crop.rmin, w as u32, h as u32).to_image();
    let small = resize(&cropped, sw as u32, sh as u32, FilterType::Triangle);
    let image = normalised_crop(&small, PixelBox::new(0, sh as u32, 0, sw as u32))?;
    let choose = sample
        .choose
        .iter()
        .map(|&c| {
            let (r, col) = (c as usize / w, c as usize % w);
            let (r2, c2) = (
                ((r as f64 * scale) as usize).min(sh - 1),
                ((col as f64 * scale) as usize).min(sw - 1),
            );
            (r2 * sw + c2) as i32
        })
        .collect();
    Ok((image, [sh, sw], choose))
}
