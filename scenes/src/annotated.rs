//! One RGB-D frame with its ground truth, whatever dataset it came from: a BOP split (rendered
//! or real), YCB-Video's native layout or DenseFusion's `Linemod_preprocessed` layout all read
//! into this, so training and evaluation see one type.

use image::{GrayImage, RgbImage};

use crate::bop::{BopScene, DepthMm};
use crate::error::{Error, Result};
use crate::geometry::{Intrinsics, Pose};

/// One annotated object instance of a frame.
#[derive(Debug, Clone)]
pub struct AnnotatedObject {
    /// The object id of the catalogue the frame refers to (BOP `obj_id`; YCB-Video class id;
    /// LineMod object number).
    pub obj_id: u32,
    /// Model to camera, translation in millimetres, in the frame of the catalogue's mesh.
    pub pose: Pose,
    /// The visible pixels of the instance: 255 inside, 0 outside, the frame's size.
    pub mask_visib: GrayImage,
    /// The instance's box as the dataset gives it, `[x, y, w, h]` pixels, when it has one
    /// (LineMod's `obj_bb`, BOP's `bbox_visib`); `None` means "use the mask's box".
    pub bbox_xywh: Option<[i32; 4]>,
}

/// A frame: colour, depth in millimetres (0 = no measurement), the camera and its objects.
#[derive(Debug, Clone)]
pub struct AnnotatedFrame {
    /// Where the frame came from, for messages and logs (`"train/000001/000004"`).
    pub source: String,
    pub rgb: RgbImage,
    /// Depth in millimetres, the frame's size; 0 where the sensor had no reading.
    pub depth_mm: DepthMm,
    pub intrinsics: Intrinsics,
    pub objects: Vec<AnnotatedObject>,
}

impl AnnotatedFrame {
    /// Checks that every image has the colour image's size and the intrinsics agree with it.
    pub fn validate(&self) -> Result<()> {
        let (w, h) = self.rgb.dimensions();
        let bad = |field: &str, found: (u32, u32)| {
            Err(Error::format(
                &self.source,
                field,
                format!(
                    "expected {w}x{h} (the RGB image's size), found {}x{}",
                    found.0, found.1
                ),
            ))
        };
        if self.depth_mm.dimensions() != (w, h) {
            return bad("depth", self.depth_mm.dimensions());
        }
        if (self.intrinsics.width, self.intrinsics.height) != (w, h) {
            return bad(
                "intrinsics",
                (self.intrinsics.width, self.intrinsics.height),
            );
        }
        for (i, o) in self.objects.iter().enumerate() {
            if o.mask_visib.dimensions() != (w, h) {
                return bad(
                    &format!("objects[{i}].mask_visib"),
                    o.mask_visib.dimensions(),
                );
            }
        }
        Ok(())
    }
}

impl BopScene {
    /// Image `im_id` with all its instances (visible masks from `mask_visib/`, boxes from
    /// `scene_gt_info.json`'s `bbox_visib` when present).
    pub fn annotated_frame(&self, im_id: u32) -> Result<AnnotatedFrame> {
        let rgb = self.load_rgb(im_id)?;
        let depth_mm = self.load_depth_mm(im_id)?;
        let (w, h) = rgb.dimensions();
        let camera = self.camera(im_id).ok_or_else(|| {
            Error::format(
                self.dir().join(crate::bop::layout::SCENE_CAMERA_JSON),
                format!("image \"{im_id}\""),
                "missing; expected a cam_K for every image",
            )
        })?;
        let intrinsics = camera.intrinsics(w, h).ok_or_else(|| {
            Error::format(
                self.dir().join(crate::bop::layout::SCENE_CAMERA_JSON),
                format!("image \"{im_id}\".cam_K"),
                "missing or not a pinhole matrix",
            )
        })?;
        let infos = self.gt_info(im_id);
        let objects = self
            .gt(im_id)
            .iter()
            .enumerate()
            .map(|(gt_id, gt)| {
                Ok(AnnotatedObject {
                    obj_id: gt.obj_id,
                    pose: gt.pose,
                    mask_visib: self.load_mask_visib(im_id, gt_id)?,
                    bbox_xywh: infos.and_then(|i| i.get(gt_id)).map(|i| i.bbox_visib),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let frame = AnnotatedFrame {
            source: format!("{}/{im_id:06}", self.dir().display()),
            rgb,
            depth_mm,
            intrinsics,
            objects,
        };
        frame.validate()?;
        Ok(frame)
    }
}
