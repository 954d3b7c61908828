//! The colour input of the network: DenseFusion's crop, normalised as it does it
//! (`datasets/*/dataset.py`).
//!
//! DenseFusion applies torchvision's ImageNet `Normalize` to the **0-255** values, not to
//! 0-1 values as the mean and std are meant for, so its inputs reach about +-1100. The
//! released weights expect exactly that, so it is reproduced here, including torchvision's
//! f32 arithmetic `x.sub(mean).div(std)`.

use image::RgbImage;

use super::crop::PixelBox;
use crate::error::{InferError, Result};

/// ImageNet channel means (R, G, B) of torchvision's `Normalize`, as f32 like its tensors.
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet channel standard deviations (R, G, B).
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// The whole rectangular `crop` of `rgb` (not masked) as a CHW f32 buffer of shape
/// `(3, crop.height(), crop.width())`, each 0-255 value `x` becoming
/// `(x - mean[c]) / std[c]` in f32 with [`IMAGENET_MEAN`] and [`IMAGENET_STD`].
///
/// Fails with [`InferError::Invalid`] when the crop is empty or not inside the image.
pub fn normalised_crop(rgb: &RgbImage, crop: PixelBox) -> Result<Vec<f32>> {
    let (w, h) = rgb.dimensions();
    if crop.is_empty() || !crop.fits_in(w, h) {
        return Err(InferError::Invalid(format!(
            "the crop rows {}..{}, columns {}..{} is empty or not inside the {w}x{h} image",
            crop.rmin, crop.rmax, crop.cmin, crop.cmax
        )));
    }
    let plane = crop.area();
    let mut out = vec![0.0f32; 3 * plane];
    let raw = rgb.as_raw();
    let mut i = 0;
    for v in crop.rmin..crop.rmax {
        let row = (v as usize * w as usize) * 3;
        for u in crop.cmin..crop.cmax {
            let px = row + u as usize * 3;
            for c in 0..3 {
                // Two f32 operations in this order, not a fused or precomputed 1/std: the
                // result is then bit-identical to torchvision's.
                out[c * plane + i] = (f32::from(raw[px + c]) - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
            }
            i += 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_pixel_and_layout() {
        let mut rgb = RgbImage::new(5, 4);
        rgb.put_pixel(3, 2, image::Rgb([255, 128, 0]));
        rgb.put_pixel(2, 1, image::Rgb([10, 20, 30]));
        let crop = PixelBox::new(1, 3, 2, 4); // rows 1..3, columns 2..4: 2x2
        let x = normalised_crop(&rgb, crop).unwrap();
        assert_eq!(x.len(), 12);
        // (255 - 0.485) / 0.229 = 1111.419214; (128 - 0.456) / 0.224 = 569.392857;
        // (0 - 0.406) / 0.225 = -1.804444. Pixel (3, 2) is crop index (1, 1) = 3.
        let close = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-6 * b.abs().max(1.0);
        assert!(close(x[3], 1111.419214), "{}", x[3]);
        assert!(close(x[4 + 3], 569.392857), "{}", x[7]);
        assert!(close(x[8 + 3], -1.804444), "{}", x[11]);
        // Pixel (2, 1) is crop index 0: (10 - 0.485) / 0.229 = 41.550218.
        assert!(close(x[0], 41.550218), "{}", x[0]);
        assert!(close(x[4], (20.0 - 0.456) / 0.224), "{}", x[4]);
        assert!(close(x[8], (30.0 - 0.406) / 0.225), "{}", x[8]);
        // A black pixel: -mean / std.
        assert!(close(x[1], -0.485 / 0.229), "{}", x[1]);
    }

    #[test]
    fn crop_outside_the_image_is_an_error() {
        let rgb = RgbImage::new(5, 4);
        let err = normalised_crop(&rgb, PixelBox::new(0, 5, 0, 2)).unwrap_err();
        assert!(err.to_string().contains("5x4"), "{err}");
        assert!(normalised_crop(&rgb, PixelBox::new(1, 1, 0, 2)).is_err());
    }
}
