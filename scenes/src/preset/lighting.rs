//! `[lighting]` and `[materials]`: what lights the scene and how surfaces respond.

use serde::{Deserialize, Serialize};

use super::range::Range;

/// A light's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    /// A point light: hard shadows.
    Point,
    /// A square emitter facing the scene origin: soft shadows.
    Area,
}

/// How a light's colour is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightColour {
    /// Each of r, g, b uniform in `rgb` (BlenderProc: 0.5-1).
    Rgb,
    /// A black body at a temperature uniform in `temperature_k`, normalised to unit maximum.
    Temperature,
}

/// `[lighting]`: lights placed on a shell around the scene origin, plus ambient light standing
/// in for BlenderProc's emissive ceiling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lighting {
    /// Lights per scene, `[min, max]` within 1..=4.
    pub count: Range<u32>,
    /// Each light's kind is drawn uniformly from this list.
    pub kinds: Vec<LightKind>,
    /// Distance from the scene origin, mm.
    pub distance_mm: Range<f64>,
    /// Elevation above the support plane, degrees.
    pub elevation_deg: Range<f64>,
    /// How colours are drawn.
    pub colour: LightColour,
    /// Per-channel colour range for `colour = "rgb"`, in [0, 1].
    pub rgb: Range<f64>,
    /// Colour temperature range for `colour = "temperature"`, kelvin.
    pub temperature_k: Range<f64>,
    /// Light strength: 1 makes a white Lambertian surface facing the light 1 m away render at
    /// full scale (before exposure); it falls off with the squared distance.
    pub intensity: Range<f64>,
    /// Side length of area lights, mm.
    pub area_size_mm: Range<f64>,
    /// Uniform ambient light as a fraction of full scale, in [0, 1].
    pub ambient: Range<f64>,
    /// A square emitter above the room facing down, in every view besides the `count` lights
    /// (BlenderProc's emissive ceiling plane); none when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<CeilingLight>,
}

/// `[lighting.ceiling]`: BlenderProc's emissive plane above the room, drawn per view from its
/// own stream (so adding it changes no other draw). Its colour is drawn from `lighting.rgb`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CeilingLight {
    /// Height of the emitter's centre above the support plane, mm (BlenderProc: 10 m).
    pub height_mm: Range<f64>,
    /// Side of the square, mm (BlenderProc: 6 m).
    pub size_mm: Range<f64>,
    /// Strength as for the other lights: the intensity along the normal, 1 lighting a white
    /// surface 1 m away to full scale.
    pub intensity: Range<f64>,
}

impl Default for CeilingLight {
    fn default() -> Self {
        CeilingLight {
            height_mm: Range::new(10_000.0, 10_000.0),
            size_mm: Range::new(6000.0, 6000.0),
            intensity: Range::new(25.0, 50.0),
        }
    }
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            count: Range::new(1, 2),
            kinds: vec![LightKind::Point, LightKind::Area],
            distance_mm: Range::new(1000.0, 1500.0),
            elevation_deg: Range::new(5.0, 89.0),
            colour: LightColour::Rgb,
            rgb: Range::new(0.8, 1.0),
            temperature_k: Range::new(3500.0, 6500.0),
            intensity: Range::new(0.8, 1.5),
            area_size_mm: Range::new(100.0, 400.0),
            ambient: Range::new(0.15, 0.3),
            ceiling: None,
        }
    }
}

/// `[materials]`: per-object material randomisation, drawn once per object per scene
/// (BlenderProc randomises the principled BSDF's roughness and specular uniformly in 0-1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Materials {
    /// Specular strength, in [0, 1] (0 = purely diffuse).
    pub specular: Range<f64>,
    /// Roughness, in [0, 1] (0 = mirror-like highlight; a Phong renderer maps it to shininess).
    pub roughness: Range<f64>,
    /// glTF metallic, in [0, 1] (0 = dielectric, 1 = metal); only the path tracer reads it.
    /// It is drawn from its own stream, so adding it changes no other draw.
    pub metallic: Range<f64>,
    /// Use the mesh file's own metallic and roughness where it has them (glTF's factors, an
    /// MTL's `Ns`), with glTF's specular level (0.5), instead of the drawn values (which are
    /// still drawn, so the other draws keep their values).
    pub from_file: bool,
    /// Each colour channel of the texture or vertex colour is scaled by a factor uniform in
    /// `1 ± colour_jitter`, in [0, 1].
    pub colour_jitter: f64,
    /// The whole texture or vertex colour is scaled by a factor uniform in
    /// `1 ± brightness_jitter`, in [0, 1].
    pub brightness_jitter: f64,
}

impl Default for Materials {
    fn default() -> Self {
        Materials {
            specular: Range::new(0.0, 0.5),
            roughness: Range::new(0.3, 1.0),
            metallic: Range::new(0.0, 0.0),
            from_file: false,
            colour_jitter: 0.05,
            brightness_jitter: 0.1,
        }
    }
}
