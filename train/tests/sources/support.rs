//! Helpers of the source tests: frame comparison and projections written from the pinhole
//! model directly.

use image::GrayImage;
use scenes::AnnotatedFrame;
use scenes::glam::DVec3;

/// Asserts that two frames hold the same pixels, camera and objects, bit for bit.
pub fn assert_same_frame(a: &AnnotatedFrame, b: &AnnotatedFrame, what: &str) {
    assert_eq!(a.rgb.dimensions(), b.rgb.dimensions(), "{what}: size");
    assert!(a.rgb.as_raw() == b.rgb.as_raw(), "{what}: rgb differs");
    let bits = |f: &AnnotatedFrame| {
        f.depth_mm
            .as_raw()
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    };
    assert!(bits(a) == bits(b), "{what}: depth differs");
    assert_eq!(a.intrinsics, b.intrinsics, "{what}: intrinsics");
    assert_eq!(a.objects.len(), b.objects.len(), "{what}: object count");
    for (i, (x, y)) in a.objects.iter().zip(&b.objects).enumerate() {
        assert_eq!(x.obj_id, y.obj_id, "{what}: object {i} id");
        assert_eq!(x.pose, y.pose, "{what}: object {i} pose");
        assert!(x.mask_visib == y.mask_visib, "{what}: object {i} mask");
        assert_eq!(x.bbox_xywh, y.bbox_xywh, "{what}: object {i} box");
    }
}

/// The fraction of camera-frame points (metres) that project onto a 255 pixel of `mask`:
/// `u = fx x / z + cx`, rounded; points outside the image count as misses.
pub fn fraction_on_mask(frame: &AnnotatedFrame, points_m: &[[f32; 3]], mask: &GrayImage) -> f64 {
    let k = &frame.intrinsics;
    let on = points_m
        .iter()
        .filter(|p| {
            let c = DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            if c.z <= 0.0 {
                return false;
            }
            let u = (k.fx * c.x / c.z + k.cx).round();
            let v = (k.fy * c.y / c.z + k.cy).round();
            u >= 0.0
                && v >= 0.0
                && u < f64::from(k.width)
                && v < f64::from(k.height)
                && mask.get_pixel(u as u32, v as u32).0[0] == 255
        })
        .count();
    on as f64 / points_m.len() as f64
}

/// The union of the frame's visible masks.
pub fn any_mask(frame: &AnnotatedFrame) -> GrayImage {
    let (w, h) = frame.rgb.dimensions();
    GrayImage::from_fn(w, h, |x, y| {
        let on = frame
            .objects
            .iter()
            .any(|o| o.mask_visib.get_pixel(x, y).0[0] == 255);
        image::Luma([if on { 255 } else { 0 }])
    })
}

/// Visible pixels of object `i` with a depth reading, counted directly.
pub fn visible_with_depth(frame: &AnnotatedFrame, i: usize) -> u64 {
    frame.objects[i]
        .mask_visib
        .as_raw()
        .iter()
        .zip(frame.depth_mm.as_raw())
        .filter(|&(&m, &d)| m == 255 && d > 0.0)
        .count() as u64
}
