//! Cameras: the dataset's `camera.json` and the per-image entries of `scene_camera.json`.
//!
//! Units: pixels for intrinsics, millimetres for `cam_t_w2c`; `depth_scale` converts a stored
//! 16-bit depth value to millimetres (`mm = value * depth_scale`).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::json::{self, Place};
use crate::error::{Error, Result};
use crate::geometry::{Intrinsics, Pose};

/// Positive and finite (a usable scale).
fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// The dataset-level `camera.json`: one nominal camera for the whole dataset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatasetCamera {
    pub cx: f64,
    pub cy: f64,
    pub fx: f64,
    pub fy: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Millimetres per unit of the stored depth images.
    pub depth_scale: f64,
}

impl DatasetCamera {
    pub fn from_intrinsics(k: &Intrinsics, depth_scale: f64) -> Self {
        DatasetCamera {
            cx: k.cx,
            cy: k.cy,
            fx: k.fx,
            fy: k.fy,
            width: k.width,
            height: k.height,
            depth_scale,
        }
    }

    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            width: self.width,
            height: self.height,
        }
    }

    /// Reads `camera.json` (extra keys are ignored).
    pub fn read(path: &Path) -> Result<Self> {
        let obj = json::read_object(path)?;
        let p = Place::file(path);
        let dim = |field: &str| -> Result<u32> {
            let v = p.u32(&obj, field)?;
            if v == 0 {
                return Err(p.error(Some(field), "expected a positive image size, found 0"));
            }
            Ok(v)
        };
        let cam = DatasetCamera {
            cx: p.f64(&obj, "cx")?,
            cy: p.f64(&obj, "cy")?,
            fx: p.f64(&obj, "fx")?,
            fy: p.f64(&obj, "fy")?,
            width: dim("width")?,
            height: dim("height")?,
            depth_scale: p.f64(&obj, "depth_scale")?,
        };
        if !positive(cam.depth_scale) {
            return Err(p.error(
                Some("depth_scale"),
                format!("expected a positive number, found {}", cam.depth_scale),
            ));
        }
        Ok(cam)
    }

    /// The file content, laid out like bop_toolkit's `save_json` (one key per line, sorted).
    pub fn to_json(self) -> Result<String> {
        json::check_finite(
            "camera.json",
            "cx, cy, fx, fy or depth_scale",
            &[self.cx, self.cy, self.fx, self.fy, self.depth_scale],
        )?;
        let f = |v: f64| json::dumps(&v).unwrap_or_default();
        let lines = [
            format!("  \"cx\": {}", f(self.cx)),
            format!("  \"cy\": {}", f(self.cy)),
            format!("  \"depth_scale\": {}", f(self.depth_scale)),
            format!("  \"fx\": {}", f(self.fx)),
            format!("  \"fy\": {}", f(self.fy)),
            format!("  \"height\": {}", self.height),
            format!("  \"width\": {}", self.width),
        ];
        Ok(json::layout(&lines))
    }
}

/// One image's entry in `scene_camera.json`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraEntry {
    /// `cam_K`: the 3x3 intrinsic matrix, row-major, in pixels.
    pub cam_k: [f64; 9],
    /// Millimetres per unit of this image's depth PNG.
    pub depth_scale: f64,
    /// `cam_R_w2c` / `cam_t_w2c`: world to camera, translation in mm (optional in BOP).
    pub cam_w2c: Option<Pose>,
}

/// The serialised form; fields in sorted order so the output matches `sort_keys=True`.
#[derive(Serialize)]
#[allow(non_snake_case)]
struct CameraJson {
    cam_K: [f64; 9],
    #[serde(skip_serializing_if = "Option::is_none")]
    cam_R_w2c: Option<[f64; 9]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cam_t_w2c: Option<[f64; 3]>,
    depth_scale: f64,
}

impl CameraEntry {
    /// A pinhole camera with no world pose.
    pub fn new(k: &Intrinsics, depth_scale: f64) -> Self {
        CameraEntry {
            cam_k: k.k_row_major(),
            depth_scale,
            cam_w2c: None,
        }
    }

    /// The intrinsics with the given image size; `None` if `cam_K` has skew or is not pinhole.
    pub fn intrinsics(&self, width: u32, height: u32) -> Option<Intrinsics> {
        Intrinsics::from_k_row_major(self.cam_k, width, height)
    }

    pub(crate) fn check(&self, what: &str) -> Result<()> {
        json::check_finite(what, "cam_K", &self.cam_k)?;
        json::check_finite(what, "depth_scale", &[self.depth_scale])?;
        if !positive(self.depth_scale) {
            return Err(Error::Invalid(format!(
                "{what}: depth_scale must be positive, found {}",
                self.depth_scale
            )));
        }
        if let Some(p) = &self.cam_w2c {
            json::check_finite(what, "cam_R_w2c", &p.r_row_major())?;
            json::check_finite(what, "cam_t_w2c", &p.t_mm.to_array())?;
        }
        Ok(())
    }

    /// The `  "ID": {...}` line of `scene_camera.json`.
    pub(crate) fn json_line(&self, file: &Path, im_id: u32) -> Result<String> {
        self.check(&format!("{}: image {im_id}", file.display()))?;
        let j = CameraJson {
            cam_K: self.cam_k,
            cam_R_w2c: self.cam_w2c.map(|p| p.r_row_major()),
            cam_t_w2c: self.cam_w2c.map(|p| p.t_mm.to_array()),
            depth_scale: self.depth_scale,
        };
        json::entry_line(file, &im_id.to_string(), &j)
    }
}

/// The whole `scene_camera.json` for these entries, in bop_toolkit's layout.
pub fn scene_camera_to_json(entries: &BTreeMap<u32, CameraEntry>) -> Result<String> {
    let file = Path::new(super::layout::SCENE_CAMERA_JSON);
    json::scene_file(entries, |id, e| e.json_line(file, id))
}

/// Reads `scene_camera.json`: image id -> entry. `view_level` and other extra keys are ignored.
pub fn read_scene_camera(path: &Path) -> Result<BTreeMap<u32, CameraEntry>> {
    let mut out = BTreeMap::new();
    for (id, key, value) in json::read_image_map(path)? {
        let p = Place::image(path, &key);
        let obj = p.object(&value)?;
        if !obj.contains_key("cam_K") && obj.contains_key("cam_model") {
            return Err(p.error(
                Some("cam_K"),
                "missing; this entry has \"cam_model\" instead, which is not supported (only pinhole cam_K)",
            ));
        }
        let cam_k = p.f64s::<9>(obj, "cam_K")?;
        let depth_scale = p.f64(obj, "depth_scale")?;
        if !positive(depth_scale) {
            return Err(p.error(
                Some("depth_scale"),
                format!("expected a positive number, found {depth_scale}"),
            ));
        }
        let cam_w2c = match (obj.contains_key("cam_R_w2c"), obj.contains_key("cam_t_w2c")) {
            (false, false) => None,
            (true, true) => Some(Pose::from_row_major(
                p.f64s::<9>(obj, "cam_R_w2c")?,
                p.f64s::<3>(obj, "cam_t_w2c")?,
            )),
            (true, false) => {
                return Err(p.error(Some("cam_t_w2c"), "missing, but cam_R_w2c is present"));
            }
            (false, true) => {
                return Err(p.error(Some("cam_R_w2c"), "missing, but cam_t_w2c is present"));
            }
        };
        out.insert(
            id,
            CameraEntry {
                cam_k,
                depth_scale,
                cam_w2c,
            },
        );
    }
    Ok(out)
}
