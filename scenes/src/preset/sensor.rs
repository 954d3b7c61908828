//! `[sensor]`: simulated sensor imperfections of the depth and RGB images.
//!
//! Ground truth is never noisy: `scene_gt.json`, `mask/`, `mask_visib/` and the visibility in
//! `scene_gt_info.json` come from the ideal render; only the `depth/` and `rgb/` images carry
//! these effects, and `px_count_valid` counts the pixels where the noisy depth is nonzero.
//! Every default is "off", so an omitted `[sensor]` is a clean sensor.

use serde::{Deserialize, Serialize};

use super::range::Range;

/// Which sensor's axial depth noise to imitate. The size of the noise is set by
/// `sigma_at_1m_mm` and `sigma_z_exponent`: `sigma(z) = sigma_at_1m_mm * (z / 1000 mm) ^
/// sigma_z_exponent`. Typical values, from the sources the first column names:
///
/// | model | sigma_at_1m_mm | sigma_z_exponent | extra artefacts the renderer adds |
/// |---|---|---|---|
/// | `kinect` (structured light, Nguyen 2012) | 1.9 | 2 | grazing-angle term, disparity steps |
/// | `azure` (ToF, BlenderProc) | 1.0 | 1 | none beyond the fields below |
/// | `realsense` (active stereo, D4xx) | 2.6 | 2 | none beyond the fields below |
/// | `gaussian` | any | any | none |
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DepthNoiseModel {
    /// Exact depth (only rounded to `depth_scale` units).
    None,
    Gaussian,
    Kinect,
    Azure,
    Realsense,
}

/// `[sensor.depth]`: depth-image noise and missing depth. A missing pixel is written as 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthSensor {
    /// The noise model.
    pub noise: DepthNoiseModel,
    /// Axial noise standard deviation at 1 m, mm; must be 0 with `noise = "none"`.
    pub sigma_at_1m_mm: f64,
    /// How the standard deviation grows with z (the exponent of z / 1 m), in [0, 4].
    pub sigma_z_exponent: f64,
    /// Standard deviation of random pixel shifts of the depth image, pixels (Kinect 0.5,
    /// Azure 0.25).
    pub lateral_sigma_px: f64,
    /// Depth is missing where the angle between the surface normal and the view ray exceeds
    /// this, degrees (90 = never).
    pub grazing_dropout_deg: f64,
    /// Depth is missing where the max - min over a 3x3 window exceeds this, mm (0 = never;
    /// BlenderProc's Azure model: 800).
    pub edge_dropout_mm: f64,
    /// Probability that any pixel's depth is missing, in [0, 1].
    pub dropout_probability: f64,
    /// Depth is rounded to multiples of this before encoding, mm (0 = only the
    /// `depth_scale` rounding).
    pub quantisation_mm: f64,
    /// Depth outside this working range is missing, mm (none = unlimited).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_mm: Option<Range<f64>>,
}

impl Default for DepthSensor {
    fn default() -> Self {
        DepthSensor {
            noise: DepthNoiseModel::None,
            sigma_at_1m_mm: 0.0,
            sigma_z_exponent: 0.0,
            lateral_sigma_px: 0.0,
            grazing_dropout_deg: 90.0,
            edge_dropout_mm: 0.0,
            dropout_probability: 0.0,
            quantisation_mm: 0.0,
            range_mm: None,
        }
    }
}

impl DepthSensor {
    /// Whether the depth image is the exact render.
    pub fn is_clean(&self) -> bool {
        self.noise == DepthNoiseModel::None
            && self.lateral_sigma_px == 0.0
            && self.grazing_dropout_deg >= 90.0
            && self.edge_dropout_mm == 0.0
            && self.dropout_probability == 0.0
            && self.quantisation_mm == 0.0
            && self.range_mm.is_none()
    }
}

/// `[sensor.rgb]`: image noise, applied in linear intensity (0-1) before tone mapping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RgbSensor {
    /// Shot noise: variance per unit of linear intensity (`a` in sigma^2 = a I + b).
    pub shot_noise: f64,
    /// Read noise standard deviation in linear intensity (`b = read_noise^2`).
    pub read_noise: f64,
    /// Gaussian blur standard deviation per image, pixels (0 = sharp).
    pub blur_sigma_px: Range<f64>,
    /// Exposure is scaled by 2^u with u uniform in `± exposure_jitter_stops`.
    pub exposure_jitter_stops: f64,
    /// Each channel's gain is scaled by a factor uniform in `1 ± white_balance_jitter`, in
    /// [0, 1).
    pub white_balance_jitter: f64,
}

impl Default for RgbSensor {
    fn default() -> Self {
        RgbSensor {
            shot_noise: 0.0,
            read_noise: 0.0,
            blur_sigma_px: Range::fixed(0.0),
            exposure_jitter_stops: 0.0,
            white_balance_jitter: 0.0,
        }
    }
}

impl RgbSensor {
    /// Whether the RGB image is the exact render.
    pub fn is_clean(&self) -> bool {
        self.shot_noise == 0.0
            && self.read_noise == 0.0
            && self.blur_sigma_px.max == 0.0
            && self.exposure_jitter_stops == 0.0
            && self.white_balance_jitter == 0.0
    }
}

/// `[sensor]`: depth and RGB imperfections; all off by default.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensor {
    pub depth: DepthSensor,
    pub rgb: RgbSensor,
}

impl Sensor {
    /// Whether both images are exact renders.
    pub fn is_clean(&self) -> bool {
        self.depth.is_clean() && self.rgb.is_clean()
    }
}
