//! Conversions between linear light and 8-bit sRGB.
//!
//! Shading works in linear RGB where 1 is full scale; images and textures are sRGB bytes.
//! Values above 1 clip (no filmic curve), so the documented light intensities map to pixel
//! values one to one.

use std::sync::LazyLock;

use glam::Vec3;
use image::RgbImage;
use rayon::prelude::*;

/// The sRGB transfer function (IEC 61966-2-1) on `[0, 1]`.
pub fn linear_to_srgb(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB transfer function on `[0, 1]`.
pub fn srgb_to_linear(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear value of each sRGB byte (texture and vertex-colour lookups).
static SRGB8_TO_LINEAR: LazyLock<[f32; 256]> =
    LazyLock::new(|| std::array::from_fn(|i| srgb_to_linear(i as f64 / 255.0) as f32));

/// `THRESHOLDS[k]` is the linear value above which a pixel rounds to byte `k + 1`.
static THRESHOLDS: LazyLock<[f32; 255]> =
    LazyLock::new(|| std::array::from_fn(|k| srgb_to_linear((k as f64 + 0.5) / 255.0) as f32));

/// Buckets of the linear range for the byte lookup. The narrowest gap between thresholds
/// (1 / (255 * 12.92), at the dark end) is wider than a bucket, so a bucket holds at most one
/// threshold and one comparison after the table finishes the exact rounding.
const BUCKETS: usize = 4096;

/// `BUCKET_BYTE[j]`: the byte of the linear value `j / BUCKETS`.
static BUCKET_BYTE: LazyLock<[u8; BUCKETS]> = LazyLock::new(|| {
    std::array::from_fn(|j| {
        let x = j as f32 / BUCKETS as f32;
        THRESHOLDS.partition_point(|&t| t < x) as u8
    })
});

/// The linear value of an sRGB byte.
#[inline]
pub fn srgb8_to_linear(b: u8) -> f32 {
    SRGB8_TO_LINEAR[b as usize]
}

/// The linear colour of sRGB bytes.
#[inline]
pub fn srgb8_to_linear3(c: [u8; 3]) -> Vec3 {
    let t = &*SRGB8_TO_LINEAR;
    Vec3::new(t[c[0] as usize], t[c[1] as usize], t[c[2] as usize])
}

/// A linear value as the nearest sRGB byte (clipped to `[0, 1]`; NaN gives 0).
#[inline]
pub fn linear_to_srgb8(x: f32) -> u8 {
    // The byte is the number of thresholds below x.
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    if x >= 1.0 {
        return 255;
    }
    let byte = BUCKET_BYTE[((x * BUCKETS as f32) as usize).min(BUCKETS - 1)];
    if byte < 255 && x > THRESHOLDS[byte as usize] {
        byte + 1
    } else {
        byte
    }
}

/// A linear RGB image (row-major, `width * height` pixels) as 8-bit sRGB. A buffer of the
/// wrong length is padded with black or cut, never a panic.
pub fn to_srgb8(linear: &[Vec3], width: u32, height: u32) -> RgbImage {
    let n = width as usize * height as usize;
    let mut bytes = vec![0u8; n * 3];
    let row = (width as usize).max(1);
    bytes
        .par_chunks_mut(row * 3)
        .zip(linear.par_chunks(row))
        .for_each(|(out, line)| {
            for (px, c) in out.chunks_exact_mut(3).zip(line) {
                px[0] = linear_to_srgb8(c.x);
                px[1] = linear_to_srgb8(c.y);
                px[2] = linear_to_srgb8(c.z);
            }
        });
    RgbImage::from_raw(width, height, bytes).unwrap_or_else(|| RgbImage::new(width, height))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_round_trip_and_round_exactly() {
        for b in 0..=255u8 {
            assert_eq!(linear_to_srgb8(srgb8_to_linear(b)), b);
        }
        for i in 0..=1000 {
            let x = i as f64 / 1000.0;
            let expect = (linear_to_srgb(x) * 255.0).round() as u8;
            let got = linear_to_srgb8(x as f32);
            assert!(got.abs_diff(expect) <= 1, "{x}: {got} vs {expect}");
        }
        assert_eq!(linear_to_srgb8(-1.0), 0);
        assert_eq!(linear_to_srgb8(f32::NAN), 0);
        assert_eq!(linear_to_srgb8(7.0), 255);
        assert_eq!(linear_to_srgb8(0.5), 188);
        // The table agrees with a full search everywhere, thresholds included.
        for k in 0..255 {
            let t = THRESHOLDS[k];
            for x in [
                t,
                f32::from_bits(t.to_bits() + 1),
                f32::from_bits(t.to_bits() - 1),
            ] {
                assert_eq!(
                    linear_to_srgb8(x),
                    THRESHOLDS.partition_point(|&t| t < x) as u8
                );
            }
        }
        for i in 0..100_000 {
            let x = i as f32 / 100_000.0;
            assert_eq!(
                linear_to_srgb8(x),
                THRESHOLDS.partition_point(|&t| t < x) as u8
            );
        }
    }
}
