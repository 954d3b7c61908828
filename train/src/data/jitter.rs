//! torchvision's `ColorJitter` on 8-bit RGB images, as DenseFusion applies it to every
//! training frame and every pasted image (`datasets/ycb/dataset.py`).
//!
//! The four adjustments follow torchvision's tensor definitions (`functional_tensor`) for
//! `uint8` images: each works in f32 and converts back to 8 bits by truncation, clamped to
//! 0-255; brightness, contrast and saturation blend with black, the mean grey level and the
//! per-pixel grey level (`0.2989 R + 0.587 G + 0.114 B`, itself truncated to 8 bits); hue
//! shifts the HSV hue with torchvision's own RGB/HSV conversion. As in
//! `ColorJitter.get_params`, the four run in a random order, each with a factor drawn
//! uniformly: brightness, contrast and saturation in `[max(0, 1 - s), 1 + s]`, hue in
//! `[-s, s]`; a strength of 0 leaves that adjustment out.
//!
//! DenseFusion jitters PIL images, whose enhancers round and quantise HSV slightly
//! differently (by at most a level or two); the distribution of the augmentation is the same.

use image::RgbImage;
use rand::RngExt;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

/// The jitter strengths (torchvision's `ColorJitter(brightness, contrast, saturation, hue)`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ColorJitter {
    /// Brightness factor drawn in `[max(0, 1 - brightness), 1 + brightness]`.
    pub brightness: f32,
    /// Contrast factor drawn in `[max(0, 1 - contrast), 1 + contrast]`.
    pub contrast: f32,
    /// Saturation factor drawn in `[max(0, 1 - saturation), 1 + saturation]`.
    pub saturation: f32,
    /// Hue shift drawn in `[-hue, hue]`, in turns of the colour wheel (at most 0.5).
    pub hue: f32,
}

impl Default for ColorJitter {
    /// DenseFusion's `ColorJitter(0.2, 0.2, 0.2, 0.05)`.
    fn default() -> Self {
        ColorJitter {
            brightness: 0.2,
            contrast: 0.2,
            saturation: 0.2,
            hue: 0.05,
        }
    }
}

/// One of the four adjustments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JitterOp {
    Brightness,
    Contrast,
    Saturation,
    Hue,
}

/// The factors drawn for one image, and the order they are applied in. `None`: left out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JitterParams {
    pub order: [JitterOp; 4],
    pub brightness: Option<f32>,
    pub contrast: Option<f32>,
    pub saturation: Option<f32>,
    pub hue: Option<f32>,
}

impl ColorJitter {
    /// No jitter at all.
    pub const OFF: ColorJitter = ColorJitter {
        brightness: 0.0,
        contrast: 0.0,
        saturation: 0.0,
        hue: 0.0,
    };

    /// `Err` with the field and the accepted range when a strength is unusable.
    pub fn validate(&self) -> Result<(), String> {
        for (field, s) in [
            ("brightness", self.brightness),
            ("contrast", self.contrast),
            ("saturation", self.saturation),
        ] {
            if !(s.is_finite() && s >= 0.0) {
                return Err(format!(
                    "color_jitter.{field}: expected a non-negative number, found {s}"
                ));
            }
        }
        if !(self.hue.is_finite() && (0.0..=0.5).contains(&self.hue)) {
            return Err(format!(
                "color_jitter.hue: expected a number in 0..=0.5 (turns of the colour wheel), \
                 found {}",
                self.hue
            ));
        }
        Ok(())
    }

    /// Draws the order and the factors, as `ColorJitter.get_params` does.
    pub fn draw(&self, rng: &mut impl rand::Rng) -> JitterParams {
        let mut order = [
            JitterOp::Brightness,
            JitterOp::Contrast,
            JitterOp::Saturation,
            JitterOp::Hue,
        ];
        order.shuffle(rng);
        let mut factor = |s: f32| {
            (s > 0.0).then(|| {
                let lo = (1.0 - s).max(0.0);
                rng.random_range(lo..=1.0 + s)
            })
        };
        let brightness = factor(self.brightness);
        let contrast = factor(self.contrast);
        let saturation = factor(self.saturation);
        let hue = (self.hue > 0.0).then(|| rng.random_range(-self.hue..=self.hue));
        JitterParams {
            order,
            brightness,
            contrast,
            saturation,
            hue,
        }
    }

    /// Draws the factors from `rng` and jitters `img` in place.
    pub fn apply(&self, img: &mut RgbImage, rng: &mut impl rand::Rng) {
        self.draw(rng).apply(img);
    }
}

impl JitterParams {
    /// Applies the adjustments in their order.
    pub fn apply(&self, img: &mut RgbImage) {
        for op in self.order {
            match op {
                JitterOp::Brightness => self.brightness.map(|f| adjust_brightness(img, f)),
                JitterOp::Contrast => self.contrast.map(|f| adjust_contrast(img, f)),
                JitterOp::Saturation => self.saturation.map(|f| adjust_saturation(img, f)),
                JitterOp::Hue => self.hue.map(|f| adjust_hue(img, f)),
            };
        }
    }
}

/// torchvision's `_blend` for `uint8`: `ratio a + (1 - ratio) b` in f32, clamped to 0-255,
/// truncated.
fn blend(a: u8, b: f32, ratio: f32) -> u8 {
    (ratio * f32::from(a) + (1.0 - ratio) * b).clamp(0.0, 255.0) as u8
}

/// torchvision's `rgb_to_grayscale` of one `uint8` pixel (ITU-R 601-2 luma, truncated).
pub fn grayscale(rgb: [u8; 3]) -> u8 {
    let [r, g, b] = rgb.map(f32::from);
    (0.2989 * r + 0.587 * g + 0.114 * b) as u8
}

/// `adjust_brightness`: every value scaled by `factor` (a blend with black).
pub fn adjust_brightness(img: &mut RgbImage, factor: f32) {
    for v in img.iter_mut() {
        *v = blend(*v, 0.0, factor);
    }
}

/// `adjust_contrast`: a blend with the image's mean grey level (the mean of the truncated
/// per-pixel grey levels).
pub fn adjust_contrast(img: &mut RgbImage, factor: f32) {
    let n = img.pixels().len();
    if n == 0 {
        return;
    }
    let sum: u64 = img.pixels().map(|p| u64::from(grayscale(p.0))).sum();
    let mean = (sum as f64 / n as f64) as f32;
    for v in img.iter_mut() {
        *v = blend(*v, mean, factor);
    }
}

/// `adjust_saturation`: a blend of each pixel with its own grey level.
pub fn adjust_saturation(img: &mut RgbImage, factor: f32) {
    for p in img.pixels_mut() {
        let gray = f32::from(grayscale(p.0));
        p.0 = p.0.map(|v| blend(v, gray, factor));
    }
}

/// torchvision's `_rgb2hsv` of one pixel with channels in 0-1: `(h, s, v)`, `h` in `[0, 1)`.
fn rgb_to_hsv([r, g, b]: [f32; 3]) -> [f32; 3] {
    let maxc = r.max(g).max(b);
    let minc = r.min(g).min(b);
    let eqc = maxc == minc;
    let cr = maxc - minc;
    let s = cr / if eqc { 1.0 } else { maxc };
    let cr_divisor = if eqc { 1.0 } else { cr };
    let rc = (maxc - r) / cr_divisor;
    let gc = (maxc - g) / cr_divisor;
    let bc = (maxc - b) / cr_divisor;
    let h = if maxc == r {
        bc - gc
    } else if maxc == g {
        2.0 + rc - bc
    } else {
        4.0 + gc - rc
    };
    // torch.fmod; the dividend is positive here, and Rust's `%` on floats is fmod.
    [(h / 6.0 + 1.0) % 1.0, s, maxc]
}

/// torchvision's `_hsv2rgb` of one pixel, channels in 0-1.
fn hsv_to_rgb([h, s, v]: [f32; 3]) -> [f32; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let p = (v * (1.0 - s)).clamp(0.0, 1.0);
    let q = (v * (1.0 - s * f)).clamp(0.0, 1.0);
    let t = (v * (1.0 - s * (1.0 - f))).clamp(0.0, 1.0);
    match (i as i32).rem_euclid(6) {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

/// `adjust_hue`: the hue turned by `factor` (in `[-0.5, 0.5]` turns), through torchvision's
/// HSV conversion in f32, back to 8 bits by truncation.
pub fn adjust_hue(img: &mut RgbImage, factor: f32) {
    for p in img.pixels_mut() {
        let [h, s, v] = rgb_to_hsv(p.0.map(|c| f32::from(c) / 255.0));
        // torch's `%` is Python's modulo: the result takes the divisor's sign.
        let rgb = hsv_to_rgb([(h + factor).rem_euclid(1.0), s, v]);
        p.0 = rgb.map(|c| (c * 255.0) as u8);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_round_trip_of_primary_and_grey_colours() {
        for rgb in [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.5, 0.5, 0.5],
            [0.0, 0.0, 0.0],
            [0.2, 0.6, 0.4],
        ] {
            let back = hsv_to_rgb(rgb_to_hsv(rgb));
            for c in 0..3 {
                assert!((back[c] - rgb[c]).abs() < 1e-6, "{rgb:?} -> {back:?}");
            }
        }
        // Blue: h = (4 + gc - rc) / 6 = 4 / 6.
        assert!((rgb_to_hsv([0.0, 0.0, 1.0])[0] - 4.0 / 6.0).abs() < 1e-6);
    }
}
