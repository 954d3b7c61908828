//! One RGB-D frame as the pipeline consumes it, and what a caller may say about each object.
//!
//! Depth is kept in millimetres (the file and API convention); the conversion to metres
//! happens where points are back-projected for the network.

use image::{GrayImage, RgbImage};
use scenes::Intrinsics;
use scenes::bop::{BopScene, layout};

use super::crop::PixelBox;
use crate::error::{InferError, Result};

/// A colour image, its registered depth and the camera, all of one size.
#[derive(Debug, Clone)]
pub struct RgbdFrame {
    rgb: RgbImage,
    /// Row-major, `width * height` values in millimetres; any value that is not finite and
    /// positive (0 and NaN in practice) is "no measurement".
    depth_mm: Vec<f32>,
    intrinsics: Intrinsics,
}

impl RgbdFrame {
    /// A frame from its parts. Fails with [`InferError::Invalid`] when the depth buffer does
    /// not hold `width * height` values, when the intrinsics' image size differs from the
    /// colour image's, or when the focal lengths or principal point are unusable.
    pub fn new(rgb: RgbImage, depth_mm: Vec<f32>, intrinsics: Intrinsics) -> Result<Self> {
        let (w, h) = rgb.dimensions();
        let pixels = w as usize * h as usize;
        if depth_mm.len() != pixels {
            return Err(InferError::Invalid(format!(
                "the depth image has {} values, but the colour image is {w}x{h} = {pixels} pixels",
                depth_mm.len()
            )));
        }
        if (intrinsics.width, intrinsics.height) != (w, h) {
            return Err(InferError::Invalid(format!(
                "the intrinsics are for a {}x{} image, but the colour image is {w}x{h}",
                intrinsics.width, intrinsics.height
            )));
        }
        let Intrinsics { fx, fy, cx, cy, .. } = intrinsics;
        let usable = fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0;
        if !usable || !cx.is_finite() || !cy.is_finite() {
            return Err(InferError::Invalid(format!(
                "unusable intrinsics fx {fx}, fy {fy}, cx {cx}, cy {cy}: expected finite values \
                 with positive focal lengths (pixels)"
            )));
        }
        Ok(RgbdFrame {
            rgb,
            depth_mm,
            intrinsics,
        })
    }

    /// A frame from raw 16-bit depth: `depth_mm = raw * depth_scale_mm`, 0 staying "no
    /// measurement". BOP: `depth_scale_mm` is the image's `depth_scale` (1.0 for LineMod);
    /// YCB-Video's own files: `1000 / factor_depth` = 0.1.
    pub fn from_raw_depth(
        rgb: RgbImage,
        depth: &[u16],
        depth_scale_mm: f64,
        intrinsics: Intrinsics,
    ) -> Result<Self> {
        if !(depth_scale_mm.is_finite() && depth_scale_mm > 0.0) {
            return Err(InferError::Invalid(format!(
                "depth_scale_mm must be a positive number of millimetres per depth unit, found \
                 {depth_scale_mm}"
            )));
        }
        // f32 multiplication, as scenes' BOP reader (and bop_toolkit) scales depth.
        let s = depth_scale_mm as f32;
        let depth_mm = depth.iter().map(|&d| f32::from(d) * s).collect();
        RgbdFrame::new(rgb, depth_mm, intrinsics)
    }

    /// Image `im_id` of a BOP scene: its RGB, its depth scaled by the image's `depth_scale`,
    /// and the intrinsics of its `cam_K` entry in `scene_camera.json`.
    pub fn load_bop(scene: &BopScene, im_id: u32) -> Result<Self> {
        let camera_json = scene.dir().join(layout::SCENE_CAMERA_JSON);
        let cam = scene.camera(im_id).ok_or_else(|| {
            scenes::Error::format(
                &camera_json,
                format!("image \"{im_id}\""),
                "missing; the frame's cam_K and depth_scale are needed",
            )
        })?;
        let rgb = scene.load_rgb(im_id)?;
        let depth = scene.load_depth_mm(im_id)?;
        let (w, h) = rgb.dimensions();
        if depth.dimensions() != (w, h) {
            return Err(scenes::Error::format(
                layout::depth_path(scene.dir(), im_id),
                "image size",
                format!(
                    "expected {w}x{h} pixels (the size of {}), found {}x{}",
                    scene.rgb_path(im_id)?.display(),
                    depth.width(),
                    depth.height()
                ),
            )
            .into());
        }
        let intrinsics = cam.intrinsics(w, h).ok_or_else(|| {
            scenes::Error::format(
                &camera_json,
                format!("image \"{im_id}\", field \"cam_K\""),
                format!(
                    "expected a pinhole matrix [fx, 0, cx, 0, fy, cy, 0, 0, 1] with fx, fy > 0, \
                     found {:?}",
                    cam.cam_k
                ),
            )
        })?;
        RgbdFrame::new(rgb, depth.into_raw(), intrinsics)
    }

    pub fn width(&self) -> u32 {
        self.rgb.width()
    }

    pub fn height(&self) -> u32 {
        self.rgb.height()
    }

    pub fn rgb(&self) -> &RgbImage {
        &self.rgb
    }

    /// The whole depth buffer, row-major, millimetres (0 or NaN = no measurement).
    pub fn depth_mm(&self) -> &[f32] {
        &self.depth_mm
    }

    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// The measured depth in millimetres at column `u`, row `v`; `None` where there is no
    /// measurement (a value that is not finite and positive) or outside the image.
    pub fn depth_at(&self, u: u32, v: u32) -> Option<f32> {
        if u >= self.width() || v >= self.height() {
            return None;
        }
        let d = self.depth_mm[v as usize * self.width() as usize + u as usize];
        (d.is_finite() && d > 0.0).then_some(d)
    }

    /// The parts back: colour image, depth (mm), intrinsics.
    pub fn into_parts(self) -> (RgbImage, Vec<f32>, Intrinsics) {
        (self.rgb, self.depth_mm, self.intrinsics)
    }
}

/// What a caller tells the pipeline about one object in a frame.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectHint {
    /// A segmentation mask of the frame's size: non-zero pixels are the object. (DenseFusion
    /// tests `== 255` on its 0/255 masks, which is the same there.)
    Mask(GrayImage),
    /// A box: every pixel inside it with valid depth is taken as the object.
    Box(PixelBox),
}

impl ObjectHint {
    /// The tight box of the object: the mask's box (see [`PixelBox::of_mask`]) or the given
    /// box. `None` for an empty mask or box.
    pub fn tight_box(&self) -> Option<PixelBox> {
        match self {
            ObjectHint::Mask(m) => PixelBox::of_mask(m),
            ObjectHint::Box(b) => (!b.is_empty()).then_some(*b),
        }
    }

    /// Whether pixel (column `u`, row `v`) belongs to the object; false outside the mask.
    pub fn contains(&self, u: u32, v: u32) -> bool {
        match self {
            ObjectHint::Mask(m) => {
                u < m.width() && v < m.height() && m.as_raw()[(v * m.width() + u) as usize] != 0
            }
            ObjectHint::Box(b) => b.contains(u, v),
        }
    }

    /// `Err` with a sentence naming both sizes when a mask does not match a `width` x `height`
    /// frame (a box of any size is accepted: only its overlap with the crop is used).
    pub fn check_size(&self, width: u32, height: u32) -> std::result::Result<(), String> {
        match self {
            ObjectHint::Mask(m) if m.dimensions() != (width, height) => Err(format!(
                "the object mask is {}x{}, but the frame is {width}x{height}",
                m.width(),
                m.height()
            )),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k(width: u32, height: u32) -> Intrinsics {
        Intrinsics {
            width,
            height,
            ..Intrinsics::LINEMOD
        }
    }

    #[test]
    fn sizes_must_agree() {
        let rgb = RgbImage::new(4, 3);
        assert!(RgbdFrame::new(rgb.clone(), vec![0.0; 12], k(4, 3)).is_ok());
        let err = RgbdFrame::new(rgb.clone(), vec![0.0; 11], k(4, 3)).unwrap_err();
        assert!(err.to_string().contains("11 values"), "{err}");
        assert!(err.to_string().contains("4x3 = 12"), "{err}");
        let err = RgbdFrame::new(rgb.clone(), vec![0.0; 12], k(640, 480)).unwrap_err();
        assert!(err.to_string().contains("640x480"), "{err}");
        assert!(err.to_string().contains("4x3"), "{err}");
        let bad = Intrinsics {
            fx: f64::NAN,
            ..k(4, 3)
        };
        let err = RgbdFrame::new(rgb, vec![0.0; 12], bad).unwrap_err();
        assert!(err.to_string().contains("fx NaN"), "{err}");
    }

    #[test]
    fn raw_depth_is_scaled_and_invalid_values_read_as_none() {
        let rgb = RgbImage::new(3, 2);
        // YCB-Video: factor_depth 10000, so one unit is 0.1 mm.
        let f = RgbdFrame::from_raw_depth(rgb.clone(), &[0, 10, 20, 30, 40, 7000], 0.1, k(3, 2))
            .unwrap();
        assert_eq!(f.depth_at(0, 0), None);
        assert!((f.depth_at(1, 0).unwrap() - 1.0).abs() < 1e-6);
        assert!((f.depth_at(2, 1).unwrap() - 700.0).abs() < 1e-3);
        assert_eq!(f.depth_at(3, 0), None);
        assert_eq!(f.depth_at(0, 2), None);
        assert!(RgbdFrame::from_raw_depth(rgb.clone(), &[0; 6], 0.0, k(3, 2)).is_err());
        let f = RgbdFrame::new(
            rgb,
            vec![f32::NAN, -1.0, f32::INFINITY, 5.0, 0.0, 1.0],
            k(3, 2),
        )
        .unwrap();
        assert_eq!(f.depth_at(0, 0), None);
        assert_eq!(f.depth_at(1, 0), None);
        assert_eq!(f.depth_at(2, 0), None);
        assert_eq!(f.depth_at(0, 1), Some(5.0));
    }

    #[test]
    fn hints() {
        let mut m = GrayImage::new(5, 4);
        m.put_pixel(2, 3, image::Luma([9]));
        let hint = ObjectHint::Mask(m);
        assert!(hint.contains(2, 3));
        assert!(!hint.contains(3, 2));
        assert!(!hint.contains(7, 3));
        assert_eq!(hint.tight_box(), Some(PixelBox::new(3, 4, 2, 3)));
        assert!(hint.check_size(5, 4).is_ok());
        let err = hint.check_size(640, 480).unwrap_err();
        assert!(err.contains("5x4") && err.contains("640x480"), "{err}");
        let b = ObjectHint::Box(PixelBox::new(1, 2, 1, 3));
        assert!(b.contains(2, 1) && !b.contains(3, 1) && !b.contains(2, 2));
        assert_eq!(ObjectHint::Box(PixelBox::new(1, 1, 0, 9)).tight_box(), None);
    }
}
