//! Scene presets: the TOML files that configure the renderer completely.
//!
//! `pam-render --preset builtin|ycbv|lm|FILE.toml` takes one [`Preset`]. The sections follow
//! BlenderProc's BOP recipes (its `examples/datasets/bop_challenge`), so a BlenderProc user finds
//! the knobs they know:
//!
//! | section | what |
//! |---|---|
//! | `name`, `description` | identification, written into the run's output |
//! | `[objects]` | object set, selection, targets and distractors per scene |
//! | `[camera]` | intrinsics, `depth_scale` (mm per unit), views on a spherical shell |
//! | `[scene]` | support, walls, placement (`physics` or `stable`), `[scene.physics]` |
//! | `[lighting]` | 1-4 point/area lights on a shell, colour, intensity, ambient |
//! | `[materials]` | specular, roughness, colour jitter |
//! | `[render]` | samples, shadows, AO, RGB format, EXR depth, visibility delta |
//! | `[sensor]` | depth and RGB noise; off by default; ground truth is never noisy |
//!
//! Every field may be omitted and takes its section's default, except `name`. Unknown fields
//! are errors (a typo never silently falls back to a default). Ranges are `[min, max]`,
//! `{ min = .., max = .. }` or one number; units are in the field names (`_mm`, `_deg`, `_px`,
//! `_s`, `_k`). Loading validates: syntax and type errors carry line and column, value errors
//! the field path and, when the file spells the field out, its line.
//!
//! Shipped presets: `builtin` (procedural objects, fast and clean), `ycbv` (BlenderProc's
//! `main_ycbv_random` with YCB-Video camera 1), `lm` (BlenderProc's `main_lm_upright` with the
//! LineMod camera).

mod builtin;
mod camera;
mod lighting;
mod objects;
mod range;
mod render;
mod scene;
mod sensor;
mod validate;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use camera::{Camera, CameraModel, CustomIntrinsics, NamedCamera};
pub use lighting::{CeilingLight, LightColour, LightKind, Lighting, Materials};
pub use objects::{DistractorSource, ObjectRef, ObjectSet, Objects};
pub use range::Range;
pub use render::{Integrator, MAX_PATH_DEPTH, Render, RgbFormat, Visibility};
pub use scene::{Physics, Placement, SceneSetup, Support};
pub use sensor::{DepthNoiseModel, DepthSensor, RgbSensor, Sensor};

use crate::error::{Error, Result};
use crate::geometry::Intrinsics;
use validate::FieldError;
pub use validate::{
    MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, MAX_OBJECTS_PER_SCENE, MAX_SAMPLES_PER_PIXEL,
    MAX_VIEWS_PER_SCENE,
};

/// A complete scene description for the renderer. See the module docs for the sections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Short identifier (`ycbv`); required.
    pub name: String,
    /// One or two sentences on what the preset is for.
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub objects: Objects,
    #[serde(default)]
    pub camera: Camera,
    #[serde(default)]
    pub scene: SceneSetup,
    #[serde(default)]
    pub lighting: Lighting,
    #[serde(default)]
    pub materials: Materials,
    #[serde(default)]
    pub render: Render,
    #[serde(default)]
    pub sensor: Sensor,
    #[serde(skip)]
    source: Source,
}

/// Where a preset came from, for error messages. Not part of its content: two presets with the
/// same fields are equal whatever file they were read from.
#[derive(Debug, Clone, Default)]
struct Source {
    origin: PathBuf,
    /// The text it was parsed from, to find a field's line in later errors.
    text: Option<std::sync::Arc<str>>,
}

impl PartialEq for Source {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Preset {
    /// The names of the shipped presets: `builtin`, `ycbv`, `lm`, `ycbv_pbr`, `lm_pbr`.
    pub fn names() -> &'static [&'static str] {
        builtin::NAMES
    }

    /// The shipped preset `name`, or `None` if there is none of that name.
    pub fn builtin(name: &str) -> Option<Preset> {
        let text = builtin::text(name)?;
        // The shipped files are checked by this crate's tests, so this cannot fail in a build
        // that passed them.
        Some(
            Preset::from_toml_str(text, builtin::origin(name))
                .unwrap_or_else(|e| panic!("shipped preset {name} is invalid: {e}")),
        )
    }

    /// Reads, parses and validates the preset file at `path`.
    pub fn load(path: impl AsRef<Path>) -> Result<Preset> {
        let path = path.as_ref();
        let text = crate::io::read_text(path)?;
        Preset::from_toml_str(&text, path)
    }

    /// Parses and validates preset `text`; `origin` names it in errors (a path, or a label
    /// such as `built-in preset "ycbv"`).
    pub fn from_toml_str(text: &str, origin: impl AsRef<Path>) -> Result<Preset> {
        let origin = origin.as_ref();
        let mut preset: Preset = toml::from_str(text).map_err(|e| Error::toml(origin, text, &e))?;
        preset.source = Source {
            origin: origin.to_path_buf(),
            text: Some(text.into()),
        };
        preset.validate()?;
        Ok(preset)
    }

    /// A shipped preset's name, or else a path to a preset file. A file named like a shipped
    /// preset is reached as `./ycbv`.
    pub fn resolve(arg: &str) -> Result<Preset> {
        if let Some(p) = Preset::builtin(arg) {
            return Ok(p);
        }
        let path = Path::new(arg);
        let looks_like_path = arg.contains(['/', '\\'])
            || path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
        if path.is_file() || looks_like_path {
            return Preset::load(path);
        }
        Err(Error::Invalid(format!(
            "preset {arg:?} is neither a built-in preset (one of: {}) nor an existing file",
            Preset::names().join(", ")
        )))
    }

    /// The preset as TOML, which [`Preset::from_toml_str`] reads back unchanged; a run saves
    /// it beside its output so the data can be regenerated.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| {
            Error::Invalid(format!(
                "{}: cannot write preset as TOML: {e}",
                self.origin().display()
            ))
        })
    }

    /// Writes [`Preset::to_toml_string`] to `path` atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::io::write_atomic(path.as_ref(), self.to_toml_string()?.as_bytes())
    }

    /// Where this preset was read from (a path or a `built-in preset` label; empty for one
    /// built in code).
    pub fn origin(&self) -> &Path {
        &self.source.origin
    }

    /// Checks every value: ranges ordered and in bounds, probabilities in [0, 1], 1-4 lights,
    /// at least one view, positive sizes and `depth_scale`, and their consistency. The error
    /// names the field path (`camera.distance_mm`) and what was expected.
    pub fn validate(&self) -> Result<()> {
        validate::validate(self).map_err(|e| self.field_error(e))
    }

    /// Checks `[objects]` against the object set's names in catalogue order, where BOP id `n`
    /// is `known_names[n - 1]` (YCB-Video, a full LineMod): unknown names or ids, objects
    /// selected twice, and more targets or set distractors than the set can supply without
    /// repeats. The error lists the known objects. For a set whose ids have gaps use
    /// [`Preset::selected_objects`].
    pub fn validate_objects(&self, known_names: &[&str]) -> Result<()> {
        let known: Vec<(u32, &str)> = (1..).zip(known_names.iter().copied()).collect();
        self.selected_objects(&known).map(|_| ())
    }

    /// The indices into `known` (`(BOP obj_id, name)` in catalogue order) of the objects
    /// targets are drawn from, all of them when `objects.select` is empty, after the checks
    /// of [`Preset::validate_objects`].
    pub fn selected_objects(&self, known: &[(u32, &str)]) -> Result<Vec<usize>> {
        validate::select_objects(self, known).map_err(|e| self.field_error(e))
    }

    /// The intrinsics images are rendered with: the camera's, scaled to
    /// `render.image_size_px` when that is set.
    pub fn intrinsics(&self) -> Intrinsics {
        let k = self.camera.intrinsics.intrinsics();
        match self.render.image_size_px {
            Some([w, h]) if (w, h) != (k.width, k.height) => {
                let mut s = k.scaled(w as f64 / k.width as f64);
                s.width = w;
                s.height = h;
                s
            }
            _ => k,
        }
    }

    fn field_error(&self, e: FieldError) -> Error {
        // A line is only worth giving while the preset still says what its text says; one
        // changed in code after loading would point at a stale value.
        let line = self
            .source
            .text
            .as_deref()
            .filter(|t| toml::from_str::<Preset>(t).is_ok_and(|p| p == *self))
            .and_then(|t| validate::line_of(t, &e.path));
        let place = match line {
            Some(l) => format!("{} (line {l})", e.path),
            None => e.path,
        };
        Error::format(&self.source.origin, place, e.message)
    }
}
