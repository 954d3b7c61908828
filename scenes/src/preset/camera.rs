//! `[camera]`: the pinhole camera and how its views are sampled around the scene.

use std::fmt;

use serde::de::{self, Deserializer, IntoDeserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};

use super::range::Range;
use crate::geometry::Intrinsics;

/// A camera whose intrinsics the project knows (`crate::geometry::Intrinsics` constants).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NamedCamera {
    /// YCB-Video camera 1 (synthetic data and videos 0000-0059), 640x480.
    #[serde(rename = "ycbv1")]
    Ycbv1,
    /// YCB-Video camera 2 (videos 0060 and later), 640x480.
    #[serde(rename = "ycbv2")]
    Ycbv2,
    /// The LineMod Kinect, 640x480.
    #[serde(rename = "lm")]
    Lm,
}

impl NamedCamera {
    /// The camera's intrinsics.
    pub fn intrinsics(self) -> Intrinsics {
        match self {
            NamedCamera::Ycbv1 => Intrinsics::YCBV_CAMERA_1,
            NamedCamera::Ycbv2 => Intrinsics::YCBV_CAMERA_2,
            NamedCamera::Lm => Intrinsics::LINEMOD,
        }
    }
}

/// Intrinsics written out in the preset: focal lengths and principal point in pixels (OpenCV
/// convention, pixel centres at integers), image size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomIntrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

impl From<CustomIntrinsics> for Intrinsics {
    fn from(c: CustomIntrinsics) -> Self {
        Intrinsics {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
        }
    }
}

/// `intrinsics = "ycbv1"` or `intrinsics = { fx = .., fy = .., cx = .., cy = .., width = ..,
/// height = .. }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum CameraModel {
    Named(NamedCamera),
    Custom(CustomIntrinsics),
}

impl CameraModel {
    /// The intrinsics this names or spells out.
    pub fn intrinsics(&self) -> Intrinsics {
        match *self {
            CameraModel::Named(n) => n.intrinsics(),
            CameraModel::Custom(c) => c.into(),
        }
    }
}

// Written by hand rather than `untagged`, so that a bad camera name or a misspelt intrinsics
// field gets serde's precise message (and toml's line) instead of "did not match any variant".
impl<'de> Deserialize<'de> for CameraModel {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = CameraModel;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a camera name (\"ycbv1\", \"ycbv2\", \"lm\") or a table \
                     { fx, fy, cx, cy, width, height }",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<CameraModel, E> {
                NamedCamera::deserialize(v.into_deserializer()).map(CameraModel::Named)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<CameraModel, A::Error> {
                CustomIntrinsics::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(CameraModel::Custom)
            }
        }
        d.deserialize_any(V)
    }
}

/// `[camera]`: intrinsics, depth encoding and the view sampler.
///
/// Views are sampled as BlenderProc's `sampler.shell` does: the camera centre lies on a
/// spherical shell around the scene origin (the centre of the support surface, z up), at a
/// uniform distance, elevation above the support plane and azimuth around z; it looks at a
/// point of interest with a random roll about its optical axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// A named camera or explicit intrinsics.
    pub intrinsics: CameraModel,
    /// Millimetres per depth-image unit (BOP `depth_scale`): 0.1 as YCB-Video and BOP PBR
    /// (a 16-bit PNG then reaches 6553.5 mm), 1.0 as LineMod.
    pub depth_scale: f64,
    /// Images rendered per scene (BlenderProc: 25).
    pub views_per_scene: u32,
    /// Distance from the scene origin to the camera centre, mm.
    pub distance_mm: Range<f64>,
    /// Elevation of the camera above the support plane, degrees (90 = straight down).
    pub elevation_deg: Range<f64>,
    /// Azimuth around the vertical axis, degrees.
    pub azimuth_deg: Range<f64>,
    /// In-plane rotation about the optical axis, degrees.
    pub roll_deg: Range<f64>,
    /// The point of interest is the target closest to the mean of this many random targets
    /// (BlenderProc's `compute_poi`; fewer if the scene has fewer).
    pub look_at_targets: u32,
    /// Uniform jitter of the point of interest in a ball of this radius, mm.
    pub look_at_jitter_mm: f64,
    /// A view is rejected when any object is nearer to the camera than this, mm
    /// (BlenderProc's obstacle check: 300).
    pub min_clearance_mm: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            intrinsics: CameraModel::Named(NamedCamera::Ycbv1),
            depth_scale: 0.1,
            views_per_scene: 5,
            distance_mm: Range::new(500.0, 900.0),
            elevation_deg: Range::new(15.0, 75.0),
            azimuth_deg: Range::new(0.0, 360.0),
            roll_deg: Range::new(-45.0, 45.0),
            look_at_targets: 3,
            look_at_jitter_mm: 20.0,
            min_clearance_mm: 300.0,
        }
    }
}
