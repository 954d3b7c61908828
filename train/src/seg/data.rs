//! The images of a segmentation run: where frames come from, how one becomes a training or
//! validation sample (labels, scale, augmentation), which frames an epoch visits, and how
//! samples become the network's input tensors.
//!
//! [`SegFrames`] reads a BOP split through `scenes` directly; it has the `len` / `frame` shape
//! of the data pipeline's `FrameSource`, for which it can be swapped once that is shared.
//!
//! Every random choice comes from a stream seeded by the run seed, a purpose and the epoch
//! and sample indices ([`stream_seed`]), so a sample is augmented the same way however the
//! epoch is batched, threaded or resumed.

use std::path::Path;

use burn::prelude::*;
use image::imageops::{self, FilterType};
use image::{GrayImage, RgbImage};
use pam_infer::segmentation::{LabelMap, scaled_size, segnet_input};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use scenes::AnnotatedFrame;
use scenes::bop::{BopScene, BopSplit};

use super::config::SegAugmentConfig;
use super::labels::{ClassMap, label_map};
use crate::data::jitter::ColorJitter;
use crate::error::{Result, TrainError};

/// The frames of a BOP split, every image of every scene, in scene then image order.
#[derive(Debug, Clone)]
pub struct SegFrames {
    name: String,
    scenes: Vec<BopScene>,
    /// (index into `scenes`, im_id) of each frame.
    frames: Vec<(usize, u32)>,
}

impl SegFrames {
    /// Opens the split folder and reads every scene's annotations (images are read later, one
    /// frame at a time). Fails on a split without images.
    pub fn open_bop(split_dir: &Path) -> Result<Self> {
        let split = BopSplit::open(split_dir)?;
        let mut scenes = Vec::new();
        let mut frames = Vec::new();
        for scene_id in split.scene_ids()? {
            let scene = split.scene(scene_id)?;
            frames.extend(scene.image_ids().into_iter().map(|im| (scenes.len(), im)));
            scenes.push(scene);
        }
        if frames.is_empty() {
            return Err(TrainError::Scenes(scenes::Error::format(
                split_dir,
                "split",
                "no images; expected scene folders (000000, ...) with scene_gt.json entries",
            )));
        }
        Ok(SegFrames {
            name: split_dir.display().to_string(),
            scenes,
            frames,
        })
    }

    /// The split folder, for messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Frame `i` (`i < len()`) with its instances, read from its files.
    /// Per label (0 the background, `k + 1` class `k` of `classes`): the visible pixels over
    /// every frame and the frames holding any, from `scene_gt_info.json`'s `px_count_visib`;
    /// and the pixels of one image (the first frame's: a split's frames share their camera).
    pub fn label_pixels(&self, classes: &ClassMap) -> Result<(Vec<u64>, Vec<u64>, u64)> {
        let (first_scene, first_im) = self.frames[0];
        let rgb = self.scenes[first_scene].load_rgb(first_im)?;
        let image_pixels = u64::from(rgb.width()) * u64::from(rgb.height());
        let labels = classes.len() + 1;
        let (mut pixels, mut images) = (vec![0u64; labels], vec![0u64; labels]);
        for &(s, im) in &self.frames {
            let scene = &self.scenes[s];
            let infos = scene.gt_info(im).ok_or_else(|| {
                TrainError::Scenes(scenes::Error::format(
                    scene.dir().join("scene_gt_info.json"),
                    format!("image \"{im}\""),
                    "missing; balance_classes needs every frame's visible pixel counts",
                ))
            })?;
            let mut present = vec![false; labels];
            let mut covered = 0u64;
            for (gt, info) in scene.gt(im).iter().zip(infos) {
                if let Some(k) = classes.class_of(gt.obj_id) {
                    pixels[k + 1] += info.px_count_visib;
                    covered += info.px_count_visib;
                    present[k + 1] |= info.px_count_visib > 0;
                }
            }
            pixels[0] += image_pixels.saturating_sub(covered);
            present[0] = true;
            for (n, p) in images.iter_mut().zip(present) {
                *n += u64::from(p);
            }
        }
        Ok((pixels, images, image_pixels))
    }

    pub fn frame(&self, i: usize) -> Result<AnnotatedFrame> {
        let (scene, im_id) = self.frames[i];
        Ok(self.scenes[scene].annotated_frame(im_id)?)
    }
}

/// One image and its labels, at the size the network trains on.
#[derive(Debug, Clone, PartialEq)]
pub struct SegSample {
    pub rgb: RgbImage,
    pub labels: LabelMap,
}

impl SegSample {
    /// A sample, checking that the labels have the image's size.
    pub fn new(rgb: RgbImage, labels: LabelMap) -> Result<Self> {
        if rgb.dimensions() != (labels.width, labels.height) {
            return Err(TrainError::Invalid(format!(
                "a {}x{} image with a {}x{} label map",
                rgb.width(),
                rgb.height(),
                labels.width,
                labels.height
            )));
        }
        Ok(SegSample { rgb, labels })
    }

    /// `(width, height)` in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.rgb.dimensions()
    }
}

/// The sample of `frame`: its label map, both resized by `scale` (1: unchanged). The size is
/// rounded to whole pixels, at least 1; colours are resampled bilinearly and labels by nearest
/// neighbour, so every label stays a class.
pub fn frame_sample(frame: &AnnotatedFrame, classes: &ClassMap, scale: f64) -> Result<SegSample> {
    frame.validate()?;
    let labels = label_map(frame, classes);
    let (w, h) = frame.rgb.dimensions();
    let (sw, sh) = scaled_size(w, h, scale);
    if (sw, sh) == (w, h) {
        return SegSample::new(frame.rgb.clone(), labels);
    }
    let rgb = imageops::resize(&frame.rgb, sw, sh, FilterType::Triangle);
    let small = imageops::resize(&gray(&labels), sw, sh, FilterType::Nearest);
    SegSample::new(rgb, label_map_of(small))
}

fn gray(labels: &LabelMap) -> GrayImage {
    GrayImage::from_raw(labels.width, labels.height, labels.labels.clone())
        .expect("width * height labels")
}

fn label_map_of(img: GrayImage) -> LabelMap {
    let (w, h) = img.dimensions();
    LabelMap::new(w, h, img.into_raw()).expect("width * height labels")
}

/// Augments a training sample in place with `rng`: DenseFusion's ColorJitter (the image
/// only), its flips (one of none, horizontal, vertical, both, equally likely; image and labels
/// together), then Gaussian pixel noise (rounded and clamped to 0-255).
pub fn augment(sample: &mut SegSample, aug: &SegAugmentConfig, rng: &mut ChaCha8Rng) {
    if aug.color_jitter {
        ColorJitter::default().apply(&mut sample.rgb, rng);
    }
    if aug.flips {
        let choice: u8 = rng.random_range(0..4);
        let mut labels = gray(&sample.labels);
        if choice & 1 != 0 {
            imageops::flip_horizontal_in_place(&mut sample.rgb);
            imageops::flip_horizontal_in_place(&mut labels);
        }
        if choice & 2 != 0 {
            imageops::flip_vertical_in_place(&mut sample.rgb);
            imageops::flip_vertical_in_place(&mut labels);
        }
        sample.labels = label_map_of(labels);
    }
    if aug.pixel_noise_sigma > 0.0 {
        let normal = Normal::new(0.0f32, aug.pixel_noise_sigma).expect("a validated sigma");
        for v in sample.rgb.iter_mut() {
            *v = (f32::from(*v) + normal.sample(rng))
                .round()
                .clamp(0.0, 255.0) as u8;
        }
    }
}

/// `sample` cut to `[width, height]` (each side at most the sample's own) at a position
/// drawn uniformly from every position where the window fits, with `rng`; image and labels
/// are cut together.
pub fn random_crop(
    sample: &SegSample,
    [width, height]: [u32; 2],
    rng: &mut ChaCha8Rng,
) -> SegSample {
    let (w, h) = sample.size();
    let (cw, ch) = (width.min(w), height.min(h));
    let x = rng.random_range(0..=w - cw);
    let y = rng.random_range(0..=h - ch);
    let rgb = imageops::crop_imm(&sample.rgb, x, y, cw, ch).to_image();
    let labels = imageops::crop_imm(&gray(&sample.labels), x, y, cw, ch).to_image();
    SegSample {
        rgb,
        labels: label_map_of(labels),
    }
}

/// What a random stream is for; part of its seed.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Stream {
    /// The order of an epoch's training frames.
    Order = 1,
    /// The augmentation of one training sample.
    Augment = 2,
    /// burn's device generator, reseeded at each epoch.
    Device = 3,
    /// The validation subset.
    Validation = 4,
    /// Where a training sample is cut ([`random_crop`]).
    Crop = 5,
}

/// The seed of stream `stream` for `(a, b)` (epoch, sample) under the run's `seed`:
/// splitmix64 over the four, so nearby inputs give unrelated streams.
pub fn stream_seed(seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    [stream as u64, a, b]
        .into_iter()
        .fold(mix(seed), |h, v| mix(h ^ mix(v)))
}

/// The random generator of stream `stream` for `(a, b)`.
pub fn stream_rng(seed: u64, stream: Stream, a: u64, b: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(stream_seed(seed, stream, a, b))
}

/// The frames epoch `epoch` trains on, in order: `count` frames (all of them when `None`)
/// from a seeded shuffle of `0..frames`; more than `frames` take further shuffles, so no frame
/// comes twice before every frame came once.
pub fn epoch_order(frames: usize, count: Option<usize>, seed: u64, epoch: usize) -> Vec<usize> {
    let count = count.unwrap_or(frames);
    let mut order = Vec::with_capacity(count);
    let mut round = 0u64;
    while order.len() < count && frames > 0 {
        let mut perm: Vec<usize> = (0..frames).collect();
        perm.shuffle(&mut stream_rng(seed, Stream::Order, epoch as u64, round));
        order.extend(perm.into_iter().take(count - order.len()));
        round += 1;
    }
    order
}

/// The validation frames: `count` of `0..frames` (all when `None` or more than there are),
/// the same seeded choice every epoch, ascending.
pub fn validation_subset(frames: usize, count: Option<usize>, seed: u64) -> Vec<usize> {
    let mut perm: Vec<usize> = (0..frames).collect();
    perm.shuffle(&mut stream_rng(seed, Stream::Validation, 0, 0));
    perm.truncate(count.unwrap_or(frames).min(frames));
    perm.sort_unstable();
    perm
}

/// Images of one size, as the network takes them.
#[derive(Debug, Clone)]
pub struct SegBatch {
    /// `[n, 3, H', W']`, normalised as [`segnet_input`] does and padded to multiples of 32.
    pub images: Tensor<4>,
    /// `[n, H, W]` class indices of the unpadded images.
    pub labels: Tensor<3, Int>,
    /// The unpadded `(width, height)`.
    pub size: (u32, u32),
}

impl SegBatch {
    /// Images in the batch.
    pub fn len(&self) -> usize {
        self.images.dims()[0]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Labelled pixels (`n * H * W`).
    pub fn pixels(&self) -> usize {
        let [n, h, w] = self.labels.dims();
        n * h * w
    }
}

/// The samples as batches on `device`, one per image size (in the order sizes first appear),
/// since a tensor batch holds images of one size.
pub fn to_batches(samples: &[SegSample], device: &Device) -> Vec<SegBatch> {
    let mut sizes: Vec<(u32, u32)> = Vec::new();
    for s in samples {
        if !sizes.contains(&s.size()) {
            sizes.push(s.size());
        }
    }
    sizes
        .into_iter()
        .map(|size| {
            let group: Vec<&SegSample> = samples.iter().filter(|s| s.size() == size).collect();
            let images = Tensor::cat(
                group.iter().map(|s| segnet_input(&s.rgb, device)).collect(),
                0,
            );
            let labels: Vec<i64> = group
                .iter()
                .flat_map(|s| s.labels.labels.iter().map(|&l| i64::from(l)))
                .collect();
            let (w, h) = size;
            let labels = Tensor::<3, Int>::from_data(
                TensorData::new(labels, [group.len(), h as usize, w as usize]),
                device,
            );
            SegBatch {
                images,
                labels,
                size,
            }
        })
        .collect()
}
