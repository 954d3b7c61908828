//! `[render]`: image quality and output formats.

use serde::{Deserialize, Serialize};

/// The RGB image format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RgbFormat {
    /// Lossless 8-bit PNG (BOP real-image splits).
    Png,
    /// JPEG (BOP PBR splits, BlenderProc `write_bop`).
    Jpg,
}

impl RgbFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            RgbFormat::Png => "png",
            RgbFormat::Jpg => "jpg",
        }
    }
}

/// Which pixels of an object's silhouette count as visible (`mask_visib`, `px_count_visib`,
/// `visib_fract`, `bbox_visib`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Visibility {
    /// bop_toolkit's `estimate_visib_mask_gt(.., visib_mode="bop19")`, as BlenderProc and
    /// `calc_gt_info.py` compute it: a silhouette pixel is visible where the object's distance
    /// (not z) is at most the scene's plus `visib_delta_mm`, the scene's distance coming from
    /// the written (quantised, noisy) depth image, or where that depth is missing.
    Bop19,
    /// The pixel centre's closest hit is the object: no tolerance, sensor depth not read.
    Exact,
}

/// How the RGB image's light is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Direct light only, Blinn-Phong highlights and an ambient term: the fast mode.
    Direct,
    /// Physically based path tracing (glTF metallic-roughness surfaces, next-event estimation
    /// with multiple importance sampling), converging to Mitsuba 3's `path` integrator.
    Path,
}

/// Most segments a path may have (`render.max_depth`).
pub const MAX_PATH_DEPTH: u32 = 64;

/// `[render]`: how images are rendered and written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Render {
    /// Rays per pixel for RGB (BlenderProc caps Cycles at 50). Depth and masks always use one
    /// ray through the pixel centre, as BlenderProc renders depth without anti-aliasing.
    pub samples_per_pixel: u32,
    /// `direct` (the fast shader) or `path` (path tracing).
    pub integrator: Integrator,
    /// Segments per path for `integrator = "path"`, as Mitsuba's `max_depth`: 1 shows only
    /// emitters, 2 adds direct light, each further step one more bounce (1 to 64).
    pub max_depth: u32,
    /// Shadow rays towards each light.
    pub shadows: bool,
    /// Ambient occlusion on the ambient term.
    pub ambient_occlusion: bool,
    /// RGB file format.
    pub rgb_format: RgbFormat,
    /// JPEG quality 1-100 for `rgb_format = "jpg"` (BlenderProc: 95).
    pub jpeg_quality: u8,
    /// Also write float z-depth in mm as OpenEXR beside the 16-bit PNG.
    pub depth_exr: bool,
    /// Also write the linear RGB radiance as OpenEXR (`rgb_linear/*.exr`), at the sRGB image's
    /// exposure, before sensor noise and tone mapping.
    pub rgb_linear_exr: bool,
    /// The visibility rule of `mask_visib` and the counts and box made from it.
    pub visibility: Visibility,
    /// Tolerance of the `bop19` visibility rule, mm (BOP's `delta`: 15); `exact` ignores it.
    pub visib_delta_mm: f64,
    /// Output size `[width, height]` in pixels, overriding the camera's; the intrinsics are
    /// scaled with it, so it must keep the camera's aspect ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image_size_px: Option<[u32; 2]>,
}

impl Default for Render {
    fn default() -> Self {
        Render {
            samples_per_pixel: 4,
            integrator: Integrator::Direct,
            max_depth: 4,
            shadows: true,
            ambient_occlusion: false,
            rgb_format: RgbFormat::Png,
            jpeg_quality: 95,
            depth_exr: false,
            rgb_linear_exr: false,
            visibility: Visibility::Exact,
            visib_delta_mm: 15.0,
            image_size_px: None,
        }
    }
}
