//! Pixel-level checks of a pose against an image, written from the pinhole model directly
//! (not through the readers): where model points project, and the depth they predict.

use glam::DVec3;
use image::GrayImage;
use scenes::bop::DepthMm;
use scenes::{Intrinsics, Pose};

/// The pixel a camera-frame point (mm) falls on: `u = fx x / z + cx` rounded, pixel centres
/// at whole coordinates. `None` behind the camera or outside the image.
pub fn pixel(k: &Intrinsics, c: DVec3) -> Option<(u32, u32)> {
    if c.z <= 0.0 {
        return None;
    }
    let u = (k.fx * c.x / c.z + k.cx).round();
    let v = (k.fy * c.y / c.z + k.cy).round();
    (u >= 0.0 && v >= 0.0 && u < f64::from(k.width) && v < f64::from(k.height))
        .then_some((u as u32, v as u32))
}

/// The fraction of `points_mm` (model frame) that `pose` projects onto a mask pixel (255);
/// points outside the image count as misses.
pub fn fraction_in_mask(points_mm: &[DVec3], pose: &Pose, k: &Intrinsics, mask: &GrayImage) -> f64 {
    let hits = points_mm
        .iter()
        .filter(|&&p| {
            pixel(k, pose.transform_point(p)).is_some_and(|(u, v)| mask.get_pixel(u, v).0[0] == 255)
        })
        .count();
    hits as f64 / points_mm.len() as f64
}

/// Signed residuals `measured depth - model depth` (mm) over the mask pixels that have a
/// depth reading and a projected point. The model depth of a pixel is the smallest z of the
/// points projecting within `radius` pixels of it (the visible surface; points.xyz is sparse).
pub fn depth_residuals(
    points_mm: &[DVec3],
    pose: &Pose,
    k: &Intrinsics,
    mask: &GrayImage,
    depth_mm: &DepthMm,
    radius: i64,
) -> Vec<f64> {
    let (w, h) = (i64::from(k.width), i64::from(k.height));
    let mut zbuf = vec![f64::INFINITY; (w * h) as usize];
    for &p in points_mm {
        let c = pose.transform_point(p);
        if c.z <= 0.0 {
            continue;
        }
        let u = (k.fx * c.x / c.z + k.cx).round() as i64;
        let v = (k.fy * c.y / c.z + k.cy).round() as i64;
        for y in (v - radius).max(0)..=(v + radius).min(h - 1) {
            for x in (u - radius).max(0)..=(u + radius).min(w - 1) {
                let z = &mut zbuf[(y * w + x) as usize];
                *z = z.min(c.z);
            }
        }
    }
    let mut out = Vec::new();
    for (x, y, m) in mask.enumerate_pixels() {
        let d = f64::from(depth_mm.get_pixel(x, y).0[0]);
        let z = zbuf[(i64::from(y) * w + i64::from(x)) as usize];
        if m.0[0] == 255 && d > 0.0 && z.is_finite() {
            out.push(d - z);
        }
    }
    out
}

/// The median of `v` (NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// The median absolute value of `v`.
pub fn median_abs(v: &[f64]) -> f64 {
    median(&v.iter().map(|x| x.abs()).collect::<Vec<_>>())
}

/// The pose with its rotation transposed (the classic row/column-major mistake).
pub fn transposed(p: &Pose) -> Pose {
    Pose::new(p.r.transpose(), p.t_mm)
}

/// The pose with its translation read as metres where it is mm (or mm where it is metres).
pub fn wrong_units(p: &Pose, factor: f64) -> Pose {
    Pose::new(p.r, p.t_mm * factor)
}

/// The number of 255 pixels.
pub fn count(mask: &GrayImage) -> usize {
    mask.as_raw().iter().filter(|&&v| v == 255).count()
}

/// The union of several masks.
pub fn union(masks: &[&GrayImage]) -> GrayImage {
    let (w, h) = masks[0].dimensions();
    GrayImage::from_fn(w, h, |x, y| {
        let any = masks.iter().any(|m| m.get_pixel(x, y).0[0] == 255);
        image::Luma([if any { 255 } else { 0 }])
    })
}
