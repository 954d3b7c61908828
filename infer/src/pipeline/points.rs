//! DenseFusion's point sampling (`datasets/*/dataset.py`): pick the object's pixels with depth
//! inside the crop, draw exactly `num_points` of them, and back-project them to a cloud in metres.
//!
//! The indices (`choose`) later select the per-pixel colour embeddings of the crop, so they
//! are flat row-major indices into the crop, and the cloud is in the same order.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::crop::PixelBox;
use super::frame::{ObjectHint, RgbdFrame};
use super::outcome::NotEstimated;

/// The sampled pixels of one object and their camera-frame points.
#[derive(Debug, Clone, PartialEq)]
pub struct PointSample {
    /// Flat row-major indices into the crop (`(row - rmin) * crop.width() + (col - cmin)`),
    /// ascending when subsampled, repeated from the start when padded.
    pub choose: Vec<u32>,
    /// The back-projected pixels, camera frame (x right, y down, z forward), **metres**.
    pub points_m: Vec<[f32; 3]>,
    /// The crop the indices refer to.
    pub crop: PixelBox,
    /// How many pixels were candidates (object and valid depth) before sampling or padding.
    pub num_candidates: usize,
}

impl PointSample {
    /// The full-image pixel (column `u`, row `v`) of entry `i` of `choose`.
    pub fn pixel(&self, i: usize) -> (u32, u32) {
        let w = self.crop.width();
        let c = self.choose[i];
        (self.crop.cmin + c % w, self.crop.rmin + c / w)
    }
}

/// Samples `num_points` points of the object inside `crop`, as DenseFusion's loaders do.
///
/// Candidates are the crop's pixels that belong to `object` and have a valid depth (finite
/// and positive), in row-major order. With more than `num_points` of them a uniformly random
/// subset of exactly `num_points` is kept, in ascending order, drawn from a `ChaCha8Rng`
/// seeded with `seed` (so the result depends on the seed alone, not on threads); with fewer,
/// the list is padded by repeating it from the start (numpy's `'wrap'`). DenseFusion draws
/// its subset with numpy's global generator, so the subset itself cannot match the reference
/// run; its distribution does.
///
/// Each chosen pixel (column `u`, row `v`, full-image coordinates) with depth `d` mm becomes
/// `Z = d / 1000`, `X = (u - cx) Z / fx`, `Y = (v - cy) Z / fy` (as `dataset.py`), computed in f64
/// and rounded once to f32, which agrees with DenseFusion's f32 arithmetic to rounding.
///
/// No pixel of the object in the crop gives [`NotEstimated::EmptyMask`]; object pixels
/// without depth give [`NotEstimated::NoValidDepth`]; a mask of another size than the frame,
/// a crop outside it or `num_points == 0` give [`NotEstimated::InvalidInput`].
pub fn sample_points(
    frame: &RgbdFrame,
    object: &ObjectHint,
    crop: PixelBox,
    num_points: usize,
    seed: u64,
) -> Result<PointSample, NotEstimated> {
    let (w, h) = (frame.width(), frame.height());
    if num_points == 0 {
        return Err(NotEstimated::InvalidInput(
            "num_points must be at least 1".into(),
        ));
    }
    object
        .check_size(w, h)
        .map_err(NotEstimated::InvalidInput)?;
    if crop.is_empty() || !crop.fits_in(w, h) {
        return Err(NotEstimated::InvalidInput(format!(
            "the crop rows {}..{}, columns {}..{} is empty or not inside the {w}x{h} frame",
            crop.rmin, crop.rmax, crop.cmin, crop.cmax
        )));
    }

    let cw = crop.width();
    let mut object_pixels = 0usize;
    let mut candidates: Vec<u32> = Vec::new();
    for v in crop.rmin..crop.rmax {
        for u in crop.cmin..crop.cmax {
            if !object.contains(u, v) {
                continue;
            }
            object_pixels += 1;
            if frame.depth_at(u, v).is_some() {
                candidates.push((v - crop.rmin) * cw + (u - crop.cmin));
            }
        }
    }
    if candidates.is_empty() {
        return Err(if object_pixels == 0 {
            NotEstimated::EmptyMask
        } else {
            NotEstimated::NoValidDepth { object_pixels }
        });
    }

    let n = candidates.len();
    let choose: Vec<u32> = if n > num_points {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut picked = rand::seq::index::sample(&mut rng, n, num_points).into_vec();
        picked.sort_unstable();
        picked.into_iter().map(|i| candidates[i]).collect()
    } else {
        (0..num_points).map(|i| candidates[i % n]).collect()
    };

    let k = frame.intrinsics();
    let mut sample = PointSample {
        choose,
        points_m: Vec::with_capacity(num_points),
        crop,
        num_candidates: n,
    };
    for i in 0..num_points {
        let (u, v) = sample.pixel(i);
        let d_mm = frame.depth_at(u, v).expect("candidates have valid depth");
        let p = k.back_project(f64::from(u), f64::from(v), f64::from(d_mm) / 1000.0);
        let p = [p.x as f32, p.y as f32, p.z as f32];
        if !p.iter().all(|c| c.is_finite()) {
            return Err(NotEstimated::NonFiniteInput(format!(
                "the point of pixel (column {u}, row {v}) at depth {d_mm} mm is {p:?}"
            )));
        }
        sample.points_m.push(p);
    }
    Ok(sample)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, RgbImage};
    use scenes::Intrinsics;

    fn frame(depth: Vec<f32>, w: u32, h: u32) -> RgbdFrame {
        let k = Intrinsics {
            fx: 500.0,
            fy: 400.0,
            cx: 2.0,
            cy: 1.0,
            width: w,
            height: h,
        };
        RgbdFrame::new(RgbImage::new(w, h), depth, k).unwrap()
    }

    #[test]
    fn one_pixel_by_hand() {
        // 4x3 frame, only pixel (column 3, row 2) has depth 1000 mm: Z = 1 m,
        // X = (3 - 2) / 500 = 0.002 m, Y = (2 - 1) / 400 = 0.0025 m.
        let mut depth = vec![0.0; 12];
        depth[2 * 4 + 3] = 1000.0;
        let f = frame(depth, 4, 3);
        let crop = PixelBox::new(1, 3, 1, 4);
        let all = ObjectHint::Box(PixelBox::new(0, 3, 0, 4));
        let s = sample_points(&f, &all, crop, 3, 0).unwrap();
        // Index in the 2x3 crop: (2 - 1) * 3 + (3 - 1) = 5, repeated three times.
        assert_eq!(s.choose, vec![5, 5, 5]);
        assert_eq!(s.num_candidates, 1);
        assert_eq!(s.points_m[0], [0.002, 0.0025, 1.0]);
        assert_eq!(s.pixel(0), (3, 2));
    }

    #[test]
    fn reasons_for_no_points() {
        let f = frame(vec![0.0; 12], 4, 3);
        let crop = PixelBox::new(0, 3, 0, 4);
        let empty = ObjectHint::Mask(GrayImage::new(4, 3));
        assert_eq!(
            sample_points(&f, &empty, crop, 5, 0),
            Err(NotEstimated::EmptyMask)
        );
        let all = ObjectHint::Box(crop);
        assert_eq!(
            sample_points(&f, &all, crop, 5, 0),
            Err(NotEstimated::NoValidDepth { object_pixels: 12 })
        );
        let wrong = ObjectHint::Mask(GrayImage::new(8, 3));
        assert!(matches!(
            sample_points(&f, &wrong, crop, 5, 0),
            Err(NotEstimated::InvalidInput(m)) if m.contains("8x3")
        ));
        let outside = PixelBox::new(0, 4, 0, 4);
        assert!(matches!(
            sample_points(&f, &all, outside, 5, 0),
            Err(NotEstimated::InvalidInput(_))
        ));
        assert!(matches!(
            sample_points(&f, &all, crop, 0, 0),
            Err(NotEstimated::InvalidInput(_))
        ));
    }
}
