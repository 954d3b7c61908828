//! One DenseFusion training sample, built from one instance of an annotated frame, and the
//! tensors the networks take from it.
//!
//! The steps follow DenseFusion's loaders (`datasets/*/dataset.py`): the instance's visible mask
//! (occluded by pasted instances when that augmentation is on), the border-list crop around its
//! box, N points from the mask pixels with depth, the jittered and pasted colour crop normalised as
//! DenseFusion does, M model points with their posed copies as the target, and the translation
//! noise added to the cloud and the target alike. The crop, the point sampling and the
//! normalisation are `pam-infer`'s, so training and inference see the same inputs.
//!
//! Every random decision draws from its own stream of the sample's seed, so the sample is a
//! function of (frame, instance, objects, options, pastes, seed) alone.

use burn::prelude::*;
use pam_infer::pipeline::crop::CROP_STEP;
use pam_infer::pipeline::estimate::network_crop;
use pam_infer::pipeline::normalise::IMAGENET_STD;
use pam_infer::pipeline::{
    NotEstimated, ObjectHint, PixelBox, RgbdFrame, densefusion_crop, sample_points,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use scenes::AnnotatedFrame;
use scenes::glam::DVec3;

use super::objects::ObjectTable;
use super::options::{CropRule, SampleOptions};
use super::paste::{self, Pastes};
use super::seeds::Stream;
use crate::error::{Result, TrainError};

/// Which frame and instance a sample was made from, for messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SampleSource {
    /// The frame's [`AnnotatedFrame::source`].
    pub frame: String,
    /// Index into the frame's objects.
    pub instance: usize,
}

impl std::fmt::Display for SampleSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}, instance {}", self.frame, self.instance)
    }
}

/// One training sample, host side.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSample {
    /// The colour crop, CHW `[3, H, W]`, each 0-255 value (plus pixel noise) `x` as
    /// `(x - mean) / std` with ImageNet's mean and std (DenseFusion's normalisation).
    pub image: Vec<f32>,
    /// `[H, W]` of `image`: the crop's size (multiples of 40) times `crop_scale`.
    pub image_hw: [usize; 2],
    /// `choose` at the network's resolution (the same as `choose` when `crop_scale` is 1):
    /// what indexes the encoder's embedding.
    pub network_choose: Vec<u32>,
    /// The crop in the frame.
    pub crop: PixelBox,
    /// N flat row-major indices into the crop, of pixels of the mask with depth.
    pub choose: Vec<u32>,
    /// The N back-projected pixels plus the translation noise, camera frame, **metres**.
    pub points_m: Vec<[f32; 3]>,
    /// M points of the object's surface, object frame, **metres**.
    pub model_points_m: Vec<[f32; 3]>,
    /// `R m + t` of each model point with the ground-truth pose, plus the translation noise,
    /// camera frame, **metres**.
    pub target_m: Vec<[f32; 3]>,
    /// The translation noise added to `points_m` and `target_m`, **metres**.
    pub translation_noise_m: [f32; 3],
    /// Index into the run's object list.
    pub class: usize,
    /// Trained with the symmetric loss.
    pub symmetric: bool,
    pub obj_id: u32,
    pub source: SampleSource,
}

/// A sample's tensors, batch of one (DenseFusion trains with batch 1, `tools/train.py`).
#[derive(Debug, Clone)]
pub struct PoseTensors {
    /// `[1, 3, H, W]`.
    pub image: Tensor<4>,
    /// `[1, N, 3]`, metres.
    pub points: Tensor<3>,
    /// `[1, N]`.
    pub choose: Tensor<2, Int>,
    /// `[1, M, 3]`, metres.
    pub model_points: Tensor<3>,
    /// `[1, M, 3]`, metres.
    pub target: Tensor<3>,
    /// `[1]`.
    pub class: Tensor<1, Int>,
}

impl PoseSample {
    /// N.
    pub fn num_points(&self) -> usize {
        self.choose.len()
    }

    /// M.
    pub fn num_model_points(&self) -> usize {
        self.model_points_m.len()
    }

    /// The frame pixel (column `u`, row `v`) of `choose[i]`.
    pub fn pixel(&self, i: usize) -> (u32, u32) {
        let w = self.crop.width();
        let c = self.choose[i];
        (self.crop.cmin + c % w, self.crop.rmin + c / w)
    }

    /// The tensors on `device`.
    pub fn tensors(&self, device: &Device) -> PoseTensors {
        let [h, w] = self.image_hw;
        let n = self.num_points();
        let m = self.num_model_points();
        let flat = |p: &[[f32; 3]]| p.iter().flatten().copied().collect::<Vec<f32>>();
        // i32 like pam-infer's own inputs: burn converts to the backend's integer type.
        let choose: Vec<i32> = self.network_choose.iter().map(|&c| c as i32).collect();
        PoseTensors {
            image: Tensor::from_data(TensorData::new(self.image.clone(), [1, 3, h, w]), device),
            points: Tensor::from_data(TensorData::new(flat(&self.points_m), [1, n, 3]), device),
            choose: Tensor::from_data(TensorData::new(choose, [1, n]), device),
            model_points: Tensor::from_data(
                TensorData::new(flat(&self.model_points_m), [1, m, 3]),
                device,
            ),
            target: Tensor::from_data(TensorData::new(flat(&self.target_m), [1, m, 3]), device),
            class: Tensor::from_data(TensorData::new(vec![self.class as i32], [1]), device),
        }
    }
}

/// Why an instance gives no sample. The loader logs it and moves on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Skip {
    #[error("instance {instance} asked for, but the frame has {count}")]
    NoSuchInstance { instance: usize, count: usize },
    #[error("object {obj_id} is not one of the run's objects")]
    NotInTable { obj_id: u32 },
    #[error("only {found} visible pixels have depth; more than {needed_more_than} are needed")]
    TooFewValidDepthPixels {
        found: usize,
        needed_more_than: usize,
    },
    /// The crop rule found no box: an empty mask, or a dataset box outside the image.
    #[error("no box to crop around: the mask is empty or the dataset's box is outside the image")]
    EmptyCrop,
    /// The frame is too small for the crop DenseFusion's rule asks for.
    #[error("the crop is {height}x{width} pixels (rows x columns); both must be multiples of 40")]
    CropNotMultipleOf40 { height: u32, width: u32 },
    /// pam-infer's point sampling found no usable pixel in the crop.
    #[error("no points: {0}")]
    NoPoints(NotEstimated),
    /// The frame's parts disagree (sizes, intrinsics): the text says how.
    #[error("unusable frame: {0}")]
    BadFrame(String),
}

/// A sample or the reason there is none.
pub type Sampled = std::result::Result<PoseSample, Skip>;

/// The sample of `frame.objects[instance]` without the pasting augmentations (their switches
/// are ignored: there is nothing to paste). Unusable options give [`Skip::BadFrame`]; the
/// loader checks them once instead.
pub fn sample(
    frame: &AnnotatedFrame,
    instance: usize,
    objects: &ObjectTable,
    options: &SampleOptions,
    seed: u64,
) -> Sampled {
    let mut options = *options;
    options.augment.background = false;
    options.augment.occlusion = None;
    sample_with(frame, instance, objects, &options, &Pastes::none(), seed)
        .unwrap_or_else(|e| Err(Skip::BadFrame(e.to_string())))
}

/// The sample of `frame.objects[instance]`, pasting from `pastes` where the options ask.
///
/// `Err` for what stops a run: options that are unusable (or ask for a paste source that
/// `pastes` lacks), more model points than the object's pool holds, and failures to read a
/// background or occluder (naming the file). `Ok(Err(skip))` when this instance gives no
/// sample.
pub fn sample_with(
    frame: &AnnotatedFrame,
    instance: usize,
    objects: &ObjectTable,
    options: &SampleOptions,
    pastes: &Pastes,
    seed: u64,
) -> Result<Sampled> {
    options.validate()?;
    let aug = &options.augment;
    let backgrounds = match (aug.background, &pastes.backgrounds) {
        (false, _) => None,
        (true, Some(b)) => Some(b.as_ref()),
        (true, None) => {
            return Err(TrainError::Invalid(
                "sample options: augment.background is on, but no background source was given"
                    .into(),
            ));
        }
    };
    let occluders = match (&aug.occlusion, &pastes.occluders) {
        (None, _) => None,
        (Some(o), Some(src)) => Some((o, src.as_ref())),
        (Some(_), None) => {
            return Err(TrainError::Invalid(
                "sample options: augment.occlusion is on, but no occluder source was given".into(),
            ));
        }
    };

    let Some(object) = frame.objects.get(instance) else {
        return Ok(Err(Skip::NoSuchInstance {
            instance,
            count: frame.objects.len(),
        }));
    };
    let Some(entry) = objects.get(object.obj_id) else {
        return Ok(Err(Skip::NotInTable {
            obj_id: object.obj_id,
        }));
    };
    if options.num_model_points > entry.pool_m.len() {
        return Err(TrainError::Invalid(format!(
            "sample options: num_model_points: {} asked for, but object {}'s pool holds {}",
            options.num_model_points,
            object.obj_id,
            entry.pool_m.len()
        )));
    }
    if let Err(e) = frame.validate() {
        return Ok(Err(Skip::BadFrame(e.to_string())));
    }
    let (w, h) = frame.rgb.dimensions();
    let depth = frame.depth_mm.as_raw();

    let mut mask = object.mask_visib.clone();
    let valid = count_valid(mask.as_raw(), depth);
    if valid <= options.min_valid_depth_px {
        return Ok(Err(Skip::TooFewValidDepthPixels {
            found: valid,
            needed_more_than: options.min_valid_depth_px,
        }));
    }
    let mut front = None;
    if let Some((occlusion, source)) = occluders {
        let mut rng = ChaCha8Rng::seed_from_u64(Stream::Occlusion.seed(seed));
        let jitter = aug.color_jitter.as_ref();
        let min_valid = options.min_valid_depth_px;
        if let Some((remaining, f)) =
            paste::occlude(&mask, depth, source, occlusion, min_valid, jitter, &mut rng)?
        {
            mask = remaining;
            front = Some(f);
        }
    }

    let tight = match (options.crop, object.bbox_xywh) {
        (CropRule::DatasetBox, Some(b)) => PixelBox::from_bop_bbox(b, w, h),
        _ => PixelBox::of_mask(&mask),
    };
    let Some(tight) = tight else {
        return Ok(Err(Skip::EmptyCrop));
    };
    let crop = densefusion_crop(tight, w, h);
    if crop.is_empty()
        || !crop.height().is_multiple_of(CROP_STEP)
        || !crop.width().is_multiple_of(CROP_STEP)
    {
        return Ok(Err(Skip::CropNotMultipleOf40 {
            height: crop.height(),
            width: crop.width(),
        }));
    }

    let rgbd = match RgbdFrame::new(frame.rgb.clone(), depth.clone(), frame.intrinsics) {
        Ok(f) => f,
        Err(e) => return Ok(Err(Skip::BadFrame(e.to_string()))),
    };
    let hint = ObjectHint::Mask(mask);
    let points = match sample_points(
        &rgbd,
        &hint,
        crop,
        options.num_points,
        Stream::Points.seed(seed),
    ) {
        Ok(p) => p,
        Err(e) => return Ok(Err(Skip::NoPoints(e))),
    };
    let (mut rgb, _, _) = rgbd.into_parts();

    if let Some(j) = &aug.color_jitter {
        j.apply(
            &mut rgb,
            &mut ChaCha8Rng::seed_from_u64(Stream::Jitter.seed(seed)),
        );
    }
    if let Some(source) = backgrounds {
        let mut rng = ChaCha8Rng::seed_from_u64(Stream::Background.seed(seed));
        let bg = paste::draw_background(source, w, h, aug.color_jitter.as_ref(), &mut rng)?;
        paste::paste_background(&mut rgb, &bg, &frame.objects, crop);
    }
    if let Some(f) = &front {
        f.paste(&mut rgb, crop);
    }
    let (mut image, image_hw, network_choose) =
        match network_crop(&rgb, crop, &points, options.crop_scale) {
            Ok(x) => x,
            Err(e) => return Ok(Err(Skip::BadFrame(e.to_string()))),
        };
    if aug.pixel_noise_sigma > 0.0 {
        // (x + n - mean) / std = normalised + n / std: the noise goes onto the 0-255 values
        // before normalisation, unclamped, as DenseFusion adds it.
        let normal = Normal::new(0.0f32, aug.pixel_noise_sigma)
            .map_err(|e| TrainError::Invalid(format!("augment.pixel_noise_sigma: {e}")))?;
        let mut rng = ChaCha8Rng::seed_from_u64(Stream::PixelNoise.seed(seed));
        let plane = image_hw[0] * image_hw[1];
        for (c, values) in image.chunks_mut(plane).enumerate() {
            for v in values {
                *v += normal.sample(&mut rng) / IMAGENET_STD[c];
            }
        }
    }

    let pool = &entry.pool_m;
    let mut rng = ChaCha8Rng::seed_from_u64(Stream::ModelPoints.seed(seed));
    let mut picked =
        rand::seq::index::sample(&mut rng, pool.len(), options.num_model_points).into_vec();
    picked.sort_unstable();
    let model_points_m: Vec<[f32; 3]> = picked.into_iter().map(|i| pool[i]).collect();

    let a = aug.translation_noise_m;
    let noise = if a > 0.0 {
        let mut rng = ChaCha8Rng::seed_from_u64(Stream::Translation.seed(seed));
        [(); 3].map(|_| rng.random_range(-a..=a))
    } else {
        [0.0; 3]
    };
    let add = |p: [f32; 3]| [p[0] + noise[0], p[1] + noise[1], p[2] + noise[2]];
    let (r, t_m) = (object.pose.r, object.pose.t_mm / 1000.0);
    let target_m = model_points_m
        .iter()
        .map(|m| {
            let p = r * DVec3::from(m.map(f64::from)) + t_m;
            add(p.as_vec3().to_array())
        })
        .collect();
    let points_m = points.points_m.iter().map(|&p| add(p)).collect();

    Ok(Ok(PoseSample {
        image,
        image_hw,
        crop,
        network_choose: network_choose.into_iter().map(|c| c as u32).collect(),
        choose: points.choose,
        points_m,
        model_points_m,
        target_m,
        translation_noise_m: noise,
        class: entry.class,
        symmetric: entry.symmetric,
        obj_id: object.obj_id,
        source: SampleSource {
            frame: frame.source.clone(),
            instance,
        },
    }))
}

/// Mask pixels (non-zero) whose depth is a reading (finite and positive).
fn count_valid(mask: &[u8], depth_mm: &[f32]) -> usize {
    mask.iter()
        .zip(depth_mm)
        .filter(|&(&m, &d)| m != 0 && d.is_finite() && d > 0.0)
        .count()
}
