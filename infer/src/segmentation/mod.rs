//! The pipeline's segmentation step: a whole RGB frame through [`SegNet`] to a per-pixel class
//! map, and from that map to the object masks the crop and point sampling start from.
//!
//! [`LabelMap`] holds class indices (0 = background, k = the network's class k). Which object
//! a class index stands for is the caller's business (the model card's class list), so that
//! this module does not depend on a dataset's object ids. [`instances`] splits a class region
//! into its instances (connected pieces, cut where depth jumps).
//!
//! Input normalisation, as DenseFusion's vanilla segmentation does it: its
//! `vanilla_segmentation/data_controller.py` applies torchvision's ImageNet
//! `Normalize(mean, std)` to the **0-255** float values, the same quirk as the pose network's
//! crop ([`crate::pipeline::normalise`]), so inputs reach about +-1100.
//! A SegNet trained by that code expects exactly this, so it is reproduced here (and the
//! training side must feed its images the same way, through [`segnet_input`]).

pub mod instances;

pub use instances::{InstanceOptions, InstanceRegion, split_instances};

use burn::prelude::*;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use image::imageops::{self, FilterType};
use image::{GrayImage, RgbImage};

use crate::error::{InferError, Result};
use crate::model::segnet::{SEGNET_INPUT_MULTIPLE, SegNet};
use crate::pipeline::normalise::{IMAGENET_MEAN, IMAGENET_STD};

/// Per-pixel class indices of one image, row-major (`labels[v * width + u]` for column `u`,
/// row `v`): 0 is background, `k` is the network's class `k`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelMap {
    /// Columns, in pixels.
    pub width: u32,
    /// Rows, in pixels.
    pub height: u32,
    /// `width * height` class indices.
    pub labels: Vec<u8>,
}

impl LabelMap {
    /// A label map, checking that `labels` holds `width * height` values.
    pub fn new(width: u32, height: u32, labels: Vec<u8>) -> Result<Self> {
        let expected = width as usize * height as usize;
        if labels.len() != expected {
            return Err(InferError::Invalid(format!(
                "a {width}x{height} label map needs {expected} labels, got {}",
                labels.len()
            )));
        }
        Ok(LabelMap {
            width,
            height,
            labels,
        })
    }

    /// The class of pixel (column `u`, row `v`). Panics outside the map.
    pub fn get(&self, u: u32, v: u32) -> u8 {
        assert!(
            u < self.width && v < self.height,
            "pixel ({u}, {v}) is outside the {}x{} label map",
            self.width,
            self.height
        );
        self.labels[v as usize * self.width as usize + u as usize]
    }

    /// The mask of one class: 255 where the label is `class`, 0 elsewhere (the white-on-black
    /// convention of LineMOD's masks).
    pub fn mask_of(&self, class: u8) -> GrayImage {
        let raw = self
            .labels
            .iter()
            .map(|&l| if l == class { 255 } else { 0 })
            .collect();
        GrayImage::from_raw(self.width, self.height, raw).expect("width * height labels")
    }

    /// Pixels labelled `class`.
    pub fn count(&self, class: u8) -> usize {
        self.labels.iter().filter(|&&l| l == class).count()
    }

    /// The non-background classes with at least `min_pixels` pixels, in increasing order.
    /// A small threshold drops the speckles a segmentation net leaves in cluttered frames.
    pub fn classes_present(&self, min_pixels: usize) -> Vec<u8> {
        let mut counts = [0usize; 256];
        for &l in &self.labels {
            counts[l as usize] += 1;
        }
        (1..=u8::MAX)
            .filter(|&c| counts[c as usize] > 0 && counts[c as usize] >= min_pixels)
            .collect()
    }
}

/// `n` rounded up to a multiple of the SegNet's 32.
fn padded(n: u32) -> usize {
    (n as usize).div_ceil(SEGNET_INPUT_MULTIPLE) * SEGNET_INPUT_MULTIPLE
}

/// The SegNet input for `rgb`: `[1, 3, H', W']` with H', W' the height and width rounded up to
/// multiples of 32, each 0-255 value `x` of channel `c` becoming `(x - mean[c]) / std[c]` (ImageNet
/// [`IMAGENET_MEAN`], [`IMAGENET_STD`], applied to 0-255 as DenseFusion does; see the module
/// doc). The image sits at the top left; the padding on the right and bottom is 0, the
/// normalised value of the ImageNet mean colour, so it reads as a neutral grey.
pub fn segnet_input(rgb: &RgbImage, device: &Device) -> Tensor<4> {
    let (w, h) = rgb.dimensions();
    let (pw, ph) = (padded(w), padded(h));
    let plane = pw * ph;
    let mut data = vec![0.0f32; 3 * plane];
    for (u, v, px) in rgb.enumerate_pixels() {
        let at = v as usize * pw + u as usize;
        for c in 0..3 {
            // Subtract then divide in f32, as torchvision's `x.sub(mean).div(std)`.
            data[c * plane + at] = (f32::from(px.0[c]) - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
        }
    }
    Tensor::from_data(TensorData::new(data, [1, 3, ph, pw]), device)
}

/// `(w, h)` times `scale`, rounded, at least 1 pixel: the size a frame is resized to for a
/// network of input scale `scale`, in training and in inference alike.
pub fn scaled_size(w: u32, h: u32, scale: f64) -> (u32, u32) {
    let s = |n: u32| ((f64::from(n) * scale).round() as u32).max(1);
    (s(w), s(h))
}

/// Segments a whole frame: the class of highest logit at every pixel.
///
/// The image is resized by `input_scale` (the network's [`SegNetConfig::input_scale`];
/// bilinear, as training resizes its frames), normalised and padded by [`segnet_input`]; the
/// logits are cropped back to the resized image and resized bilinearly to the frame's size
/// (half-pixel centres), so the map has the frame's size. Runs in inference mode whatever
/// `net` and `device` are: `net.valid()` (BatchNorm on its running statistics) on `device`
/// without autodiff, so no graph is built. Panics when the net has more than 256 classes
/// (they would not fit `u8`).
///
/// [`SegNetConfig::input_scale`]: crate::model::segnet::SegNetConfig::input_scale
pub fn segment(net: &SegNet, input_scale: f64, rgb: &RgbImage, device: &Device) -> LabelMap {
    let classes = net.num_classes();
    assert!(
        classes <= 256,
        "the SegNet has {classes} classes; a label map holds at most 256"
    );
    let (w, h) = rgb.dimensions();
    if w == 0 || h == 0 {
        return LabelMap {
            width: w,
            height: h,
            labels: Vec::new(),
        };
    }
    let device = device.clone().without_autodiff();
    let net = net.valid();
    let (sw, sh) = scaled_size(w, h, input_scale);
    let resized;
    let input = if (sw, sh) == (w, h) {
        rgb
    } else {
        resized = imageops::resize(rgb, sw, sh, FilterType::Triangle);
        &resized
    };
    let logits =
        net.forward(segnet_input(input, &device))
            .slice(s![.., .., 0..sh as usize, 0..sw as usize]);
    labels_from_logits(logits, w, h)
}

/// The label map of `width` x `height` pixels that the logits `[1, C, h', w']` of a resized
/// frame give: the logits resized bilinearly to the frame (half-pixel centres, so frame pixel
/// `u` reads them at `(u + 0.5) * w' / width - 0.5`, clamped at the edges, as PyTorch's
/// `align_corners=False`), then the class of highest logit at every pixel.
pub fn labels_from_logits(logits: Tensor<4>, width: u32, height: u32) -> LabelMap {
    let [_, _, h, w] = logits.dims();
    let logits = if (w, h) == (width as usize, height as usize) {
        logits
    } else {
        interpolate(
            logits,
            InterpolateOptions::new(InterpolateMode::Bilinear)
                .with_align_corners(false)
                .with_output_size([height as usize, width as usize]),
        )
    };
    let labels = logits
        .argmax(1)
        .into_data()
        .iter::<i64>()
        .map(|k| u8::try_from(k).expect("class index below 256"))
        .collect();
    LabelMap::new(width, height, labels).expect("the logits were resized to the frame")
}
