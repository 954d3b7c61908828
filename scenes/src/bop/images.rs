//! The image files of a BOP scene: 8-bit RGB (PNG or JPEG), 16-bit depth PNG, 8-bit masks.
//!
//! Depth is handled in millimetres as `f32` on our side. On disk it is BOP's 16-bit grey PNG
//! holding `round(mm / depth_scale)`, capped at 65535, with 0 meaning "no measurement". Every
//! write goes through [`crate::io::write_atomic_with`], so a killed writer never leaves a
//! truncated image under its final name.

use std::path::Path;

use image::codecs::png::PngEncoder;
use image::{DynamicImage, GrayImage, ImageBuffer, ImageFormat, Luma, RgbImage};

use crate::error::{Error, Result};

/// A depth image in millimetres; 0 (or any value that is not positive and finite) is missing.
pub type DepthMm = ImageBuffer<Luma<f32>, Vec<f32>>;

/// How RGB images are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RgbFormat {
    /// Lossless `rgb/NNNNNN.png` (real BOP test splits).
    Png,
    /// `rgb/NNNNNN.jpg` with this quality, 1..=100 (BOP PBR splits use 95).
    Jpeg { quality: u8 },
}

impl Default for RgbFormat {
    /// JPEG quality 95, as BlenderProc writes `train_pbr`.
    fn default() -> Self {
        RgbFormat::Jpeg { quality: 95 }
    }
}

impl RgbFormat {
    /// The file extension, without the dot.
    pub fn extension(&self) -> &'static str {
        match self {
            RgbFormat::Png => "png",
            RgbFormat::Jpeg { .. } => "jpg",
        }
    }
}

fn image_error(path: &Path, e: image::ImageError) -> Error {
    match e {
        image::ImageError::IoError(io) => Error::io(path, io),
        other => Error::format(path, "image data", other.to_string()),
    }
}

fn io_of(e: image::ImageError) -> std::io::Error {
    match e {
        image::ImageError::IoError(io) => io,
        other => std::io::Error::other(other),
    }
}

/// Fails unless `(width, height)` is the expected size; `source` says where it comes from.
pub(crate) fn check_size(
    path: &Path,
    found: (u32, u32),
    expected: Option<(u32, u32)>,
    source: &str,
) -> Result<()> {
    match expected {
        Some(e) if e != found => Err(Error::format(
            path,
            "image size",
            format!(
                "expected {}x{} pixels ({source}), found {}x{}",
                e.0, e.1, found.0, found.1
            ),
        )),
        _ => Ok(()),
    }
}

/// Writes an RGB image as PNG or JPEG, atomically.
pub fn write_rgb(path: &Path, rgb: &RgbImage, format: RgbFormat) -> Result<()> {
    match format {
        RgbFormat::Png => crate::io::write_atomic_with(path, |w| {
            rgb.write_with_encoder(PngEncoder::new(w)).map_err(io_of)
        }),
        RgbFormat::Jpeg { quality } => {
            if !(1..=100).contains(&quality) {
                return Err(Error::Invalid(format!(
                    "{}: JPEG quality must be 1..=100, found {quality}",
                    path.display()
                )));
            }
            let (Ok(width), Ok(height)) = (u16::try_from(rgb.width()), u16::try_from(rgb.height()))
            else {
                return Err(Error::Invalid(format!(
                    "{}: {}x{} is too large for JPEG (at most 65535 a side)",
                    path.display(),
                    rgb.width(),
                    rgb.height()
                )));
            };
            crate::io::write_atomic_with(path, |w| {
                jpeg_encoder::Encoder::new(w, quality)
                    .encode(rgb.as_raw(), width, height, jpeg_encoder::ColorType::Rgb)
                    .map_err(|e| std::io::Error::other(e.to_string()))
            })
        }
    }
}

/// The stored 16-bit value for a depth in mm: `round(mm / depth_scale)`, capped at 65535;
/// non-positive or non-finite depths (no surface) become 0.
pub fn quantize_depth(mm: f32, depth_scale: f64) -> u16 {
    let v = (f64::from(mm) / depth_scale).round();
    if v.is_finite() && v > 0.0 {
        v.min(65535.0) as u16
    } else {
        0
    }
}

/// Writes depth (mm) as a 16-bit grey PNG with the given `depth_scale` (mm per unit).
pub fn write_depth(path: &Path, depth_mm: &DepthMm, depth_scale: f64) -> Result<()> {
    if !(depth_scale.is_finite() && depth_scale > 0.0) {
        return Err(Error::Invalid(format!(
            "{}: depth_scale must be positive, found {depth_scale}",
            path.display()
        )));
    }
    // Whole-buffer loops, not per-pixel accessors: several times faster unoptimised.
    let raw: Vec<u16> = depth_mm
        .as_raw()
        .iter()
        .map(|&mm| quantize_depth(mm, depth_scale))
        .collect();
    let stored =
        ImageBuffer::<Luma<u16>, Vec<u16>>::from_raw(depth_mm.width(), depth_mm.height(), raw)
            .expect("same size as the depth image");
    crate::io::write_atomic_with(path, |w| {
        stored.write_with_encoder(PngEncoder::new(w)).map_err(io_of)
    })
}

/// `mask` with every nonzero pixel set to 255 (BOP masks are 0 or 255).
pub fn binarize(mask: &GrayImage) -> GrayImage {
    let raw = mask
        .as_raw()
        .iter()
        .map(|&v| if v != 0 { 255 } else { 0 })
        .collect();
    GrayImage::from_raw(mask.width(), mask.height(), raw).expect("same size as the mask")
}

fn is_binary(mask: &GrayImage) -> bool {
    mask.as_raw().iter().all(|&v| v == 0 || v == 255)
}

/// Writes a mask as an 8-bit grey PNG; nonzero pixels are stored as 255.
pub fn write_mask(path: &Path, mask: &GrayImage) -> Result<()> {
    let owned;
    let m = if is_binary(mask) {
        mask
    } else {
        owned = binarize(mask);
        &owned
    };
    crate::io::write_atomic_with(path, |w| {
        m.write_with_encoder(PngEncoder::new(w)).map_err(io_of)
    })
}

fn decode(path: &Path) -> Result<DynamicImage> {
    let bytes = crate::io::read_bytes(path)?;
    let format = ImageFormat::from_path(path).map_err(|e| image_error(path, e))?;
    image::load_from_memory_with_format(&bytes, format).map_err(|e| image_error(path, e))
}

/// Reads an 8-bit colour image (grey or RGBA are converted to RGB; 16-bit or float is an
/// error), checking its size when `expected` is given.
pub fn read_rgb(path: &Path, expected: Option<(u32, u32)>) -> Result<RgbImage> {
    let img = decode(path)?;
    check_size(path, (img.width(), img.height()), expected, "camera.json")?;
    match img {
        DynamicImage::ImageRgb8(rgb) => Ok(rgb),
        DynamicImage::ImageLuma8(_)
        | DynamicImage::ImageLumaA8(_)
        | DynamicImage::ImageRgba8(_) => Ok(img.to_rgb8()),
        other => Err(Error::format(
            path,
            "colour type",
            format!("expected an 8-bit RGB image, found {:?}", other.color()),
        )),
    }
}

/// Reads a 16-bit grey depth PNG and returns millimetres (`value * depth_scale`, in `f32`
/// as bop_toolkit computes it; 0 stays 0 = missing).
pub fn read_depth_mm(
    path: &Path,
    depth_scale: f64,
    expected: Option<(u32, u32)>,
) -> Result<DepthMm> {
    let img = decode(path)?;
    let DynamicImage::ImageLuma16(raw) = img else {
        return Err(Error::format(
            path,
            "colour type",
            format!(
                "expected a 16-bit greyscale depth PNG, found {:?}",
                img.color()
            ),
        ));
    };
    check_size(path, raw.dimensions(), expected, "camera.json")?;
    let s = depth_scale as f32;
    let mm: Vec<f32> = raw.as_raw().iter().map(|&v| f32::from(v) * s).collect();
    Ok(DepthMm::from_raw(raw.width(), raw.height(), mm).expect("same size as the PNG"))
}

/// Reads an 8-bit grey mask; returned with nonzero pixels as 255.
pub fn read_mask(path: &Path, expected: Option<(u32, u32)>) -> Result<GrayImage> {
    let img = decode(path)?;
    let DynamicImage::ImageLuma8(m) = img else {
        return Err(Error::format(
            path,
            "colour type",
            format!(
                "expected an 8-bit greyscale mask PNG, found {:?}",
                img.color()
            ),
        ));
    };
    check_size(path, m.dimensions(), expected, "camera.json")?;
    Ok(if is_binary(&m) { m } else { binarize(&m) })
}
