//! Small pictures of a frame for the reports: the RGB image with each ground-truth pose's axes,
//! the depth map in false colour, and the visible masks painted over a dimmed RGB image, all
//! scaled down and encoded as JPEG.

use image::{Rgb, RgbImage};
use scenes::Result;
use scenes::bop::DepthMm;
use scenes::geometry::{Intrinsics, Pose};
use scenes::glam::DVec3;

/// The colour of object `obj_id` in masks and legends (the same in every picture): saturated
/// colours only, so that a mask stands out of the dimmed image.
pub fn object_colour(obj_id: u32) -> Rgb<u8> {
    const PALETTE: [[u8; 3]; 10] = [
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [210, 245, 60],
        [250, 190, 212],
    ];
    Rgb(PALETTE[obj_id.saturating_sub(1) as usize % PALETTE.len()])
}

/// Draws the model frame of `pose` (x red, y green, z blue, each `length_mm` long) into `rgb`,
/// three pixels wide so that it survives scaling down. Axes behind the camera are skipped.
pub fn draw_axes(rgb: &mut RgbImage, k: &Intrinsics, pose: &Pose, length_mm: f64) {
    let Some(origin) = k.project(pose.t_mm) else {
        return;
    };
    let axes = [
        (DVec3::X, Rgb([230, 30, 30])),
        (DVec3::Y, Rgb([30, 200, 30])),
        (DVec3::Z, Rgb([40, 90, 255])),
    ];
    for (axis, colour) in axes {
        let Some(end) = k.project(pose.transform_point(axis * length_mm)) else {
            continue;
        };
        let limit = 4.0 * (rgb.width() + rgb.height()) as f64;
        if !(end.x.abs() < limit && end.y.abs() < limit) {
            continue;
        }
        for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            imageproc::drawing::draw_line_segment_mut(
                rgb,
                ((origin.x + dx) as f32, (origin.y + dy) as f32),
                ((end.x + dx) as f32, (end.y + dy) as f32),
                colour,
            );
        }
    }
}

/// The depth map in false colour: near bright, far dark, no measurement black. The range is
/// the frame's own (its nearest and farthest measured pixels).
pub fn depth_colour(depth: &DepthMm) -> RgbImage {
    let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
    for p in depth.pixels() {
        let d = p.0[0];
        if d > 0.0 && d.is_finite() {
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    let range = (hi - lo).max(1.0);
    RgbImage::from_fn(depth.width(), depth.height(), |x, y| {
        let d = depth.get_pixel(x, y).0[0];
        if !(d > 0.0 && d.is_finite()) {
            return Rgb([0, 0, 0]);
        }
        ramp(1.0 - (d - lo) / range)
    })
}

/// A dark-purple to yellow ramp over `t` in `[0, 1]` (perceptually ordered, like inferno).
fn ramp(t: f32) -> Rgb<u8> {
    const STOPS: [[f32; 3]; 5] = [
        [20.0, 11.0, 52.0],
        [101.0, 21.0, 110.0],
        [188.0, 55.0, 84.0],
        [246.0, 138.0, 27.0],
        [252.0, 255.0, 164.0],
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let mix = |c: usize| (STOPS[i][c] * (1.0 - f) + STOPS[i + 1][c] * f).round() as u8;
    Rgb([mix(0), mix(1), mix(2)])
}

/// `rgb` dimmed to a third with every `(obj_id, mask)` painted in its object's colour (later
/// masks over earlier ones; visible masks do not overlap).
pub fn masks_over(rgb: &RgbImage, masks: &[(u32, image::GrayImage)]) -> RgbImage {
    let mut out = RgbImage::from_fn(rgb.width(), rgb.height(), |x, y| {
        let p = rgb.get_pixel(x, y).0;
        Rgb(p.map(|c| c / 3))
    });
    for (obj_id, mask) in masks {
        if mask.dimensions() != rgb.dimensions() {
            continue;
        }
        let colour = object_colour(*obj_id);
        for (x, y, m) in mask.enumerate_pixels() {
            if m.0[0] > 0 {
                let p = out.get_pixel_mut(x, y);
                for c in 0..3 {
                    p.0[c] = ((u16::from(p.0[c]) + 2 * u16::from(colour.0[c])) / 3) as u8;
                }
            }
        }
    }
    out
}

/// `image` scaled to `width` pixels across (never up) as JPEG bytes.
pub fn jpeg_thumbnail(image: &RgbImage, width: u32) -> Result<Vec<u8>> {
    let small;
    let image = if image.width() > width && width > 0 {
        let height =
            (u64::from(image.height()) * u64::from(width) / u64::from(image.width())).max(1) as u32;
        small = image::imageops::thumbnail(image, width, height);
        &small
    } else {
        image
    };
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 85)
        .encode_image(image)
        .map_err(|e| scenes::Error::Invalid(format!("encoding a JPEG thumbnail: {e}")))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_colour_orders_near_over_far_and_blanks_holes() {
        let depth = DepthMm::from_raw(3, 1, vec![500.0, 1500.0, 0.0]).unwrap();
        let c = depth_colour(&depth);
        let brightness = |x: u32| {
            c.get_pixel(x, 0)
                .0
                .iter()
                .map(|&v| u32::from(v))
                .sum::<u32>()
        };
        assert!(brightness(0) > brightness(1));
        assert_eq!(c.get_pixel(2, 0).0, [0, 0, 0]);
    }

    #[test]
    fn axes_start_at_the_projected_origin() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 32.0,
            cy: 32.0,
            width: 64,
            height: 64,
        };
        let mut rgb = RgbImage::new(64, 64);
        let pose = Pose::new(scenes::glam::DMat3::IDENTITY, DVec3::new(0.0, 0.0, 1000.0));
        draw_axes(&mut rgb, &k, &pose, 40.0);
        // x goes right from (32, 32) for 20 pixels, red; y down, green.
        assert_eq!(rgb.get_pixel(45, 32).0, [230, 30, 30]);
        assert_eq!(rgb.get_pixel(32, 45).0, [30, 200, 30]);
        assert_eq!(rgb.get_pixel(5, 5).0, [0, 0, 0]);
    }

    #[test]
    fn thumbnails_keep_the_aspect_ratio() {
        let img = RgbImage::new(640, 480);
        let jpeg = jpeg_thumbnail(&img, 320).unwrap();
        let back = image::load_from_memory(&jpeg).unwrap();
        assert_eq!((back.width(), back.height()), (320, 240));
    }
}
