//! Validation of a parsed preset: every rule names the field path (`camera.distance_mm`), what
//! was found and what was expected. Serde already rejected unknown fields and wrong types; this
//! checks values and their consistency.

use std::fmt::Display;

use super::Preset;
use super::camera::CameraModel;
use super::lighting::LightKind;
use super::objects::{DistractorSource, ObjectRef};
use super::range::Range;
use super::scene::{Placement, Support};
use super::sensor::DepthNoiseModel;

/// A failed rule: the dotted field path and the message.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FieldError {
    pub path: String,
    pub message: String,
}

type Check = Result<(), FieldError>;

fn fail(path: &str, message: impl Into<String>) -> Check {
    Err(FieldError {
        path: path.to_string(),
        message: message.into(),
    })
}

fn finite(path: &str, x: f64) -> Check {
    if x.is_finite() {
        Ok(())
    } else {
        fail(path, format!("{x} is not a finite number"))
    }
}

fn positive(path: &str, x: f64) -> Check {
    finite(path, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        fail(path, format!("{x}; expected a value > 0"))
    }
}

fn non_negative(path: &str, x: f64) -> Check {
    finite(path, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        fail(path, format!("{x}; expected a value >= 0"))
    }
}

fn within(path: &str, x: f64, lo: f64, hi: f64) -> Check {
    finite(path, x)?;
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        fail(path, format!("{x}; expected a value in [{lo}, {hi}]"))
    }
}

fn ordered<T: PartialOrd + Display>(path: &str, r: &Range<T>) -> Check {
    if r.min <= r.max {
        Ok(())
    } else {
        fail(
            path,
            format!("min {} > max {}; expected min <= max", r.min, r.max),
        )
    }
}

/// Finite, ordered and inside `[lo, hi]`.
fn range_within(path: &str, r: &Range<f64>, lo: f64, hi: f64) -> Check {
    finite(path, r.min)?;
    finite(path, r.max)?;
    ordered(path, r)?;
    if r.min < lo || r.max > hi {
        return fail(
            path,
            format!(
                "[{}, {}] leaves [{lo}, {hi}]; expected values in [{lo}, {hi}]",
                r.min, r.max
            ),
        );
    }
    Ok(())
}

/// Finite, ordered, `min >= 0`, and `min > 0` too when `strict`.
fn range_positive(path: &str, r: &Range<f64>, strict: bool) -> Check {
    range_within(path, r, 0.0, f64::INFINITY)?;
    if strict && r.min <= 0.0 {
        return fail(path, format!("min {}; expected min > 0", r.min));
    }
    Ok(())
}

fn size_positive(path: &str, s: [f64; 2]) -> Check {
    for (i, x) in s.iter().enumerate() {
        positive(&format!("{path}[{i}]"), *x)?;
    }
    Ok(())
}

/// The most samples per pixel (a 256 x 256 stratification grid; Mitsuba's high-quality
/// references use 4096-65536).
pub const MAX_SAMPLES_PER_PIXEL: u32 = 65_536;
/// The most annotated targets, and separately distractors, in one scene. Every object of a
/// view holds a mask the size of the image, and the amodal masks a 3x canvas each.
pub const MAX_OBJECTS_PER_SCENE: u32 = 256;
/// The most views of one scene (BOP PBR scenes have 25 views; YCB-Video videos ~2,000 frames).
pub const MAX_VIEWS_PER_SCENE: u32 = 10_000;
/// The longest image side in pixels.
pub const MAX_IMAGE_SIDE: u32 = 8_192;
/// The most pixels in an image (4096 x 4096): one view's buffers take about 100 bytes a pixel.
pub const MAX_IMAGE_PIXELS: u64 = 4_096 * 4_096;

fn at_most(path: &str, n: u32, hi: u32, why: &str) -> Check {
    if n <= hi {
        Ok(())
    } else {
        fail(path, format!("{n}; expected at most {hi} ({why})"))
    }
}

/// An image size within [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`]: `path` names the size,
/// `sides` the fields of its width and height.
fn image_size(path: &str, sides: [&str; 2], w: u32, h: u32) -> Check {
    for (side, n) in sides.iter().zip([w, h]) {
        at_least(side, n, 1)?;
    }
    for (side, n) in sides.iter().zip([w, h]) {
        at_most(side, n, MAX_IMAGE_SIDE, "the longest image side")?;
    }
    let pixels = u64::from(w) * u64::from(h);
    if pixels > MAX_IMAGE_PIXELS {
        return fail(
            path,
            format!("[{w}, {h}] is {pixels} pixels; expected at most {MAX_IMAGE_PIXELS}"),
        );
    }
    Ok(())
}

fn at_least(path: &str, n: u32, lo: u32) -> Check {
    if n >= lo {
        Ok(())
    } else {
        fail(path, format!("{n}; expected at least {lo}"))
    }
}

/// Checks every value rule; the first failure wins.
pub(crate) fn validate(p: &Preset) -> Check {
    if p.name.trim().is_empty() {
        return fail("name", "empty; expected a non-empty name");
    }
    objects(p)?;
    camera(p)?;
    scene(p)?;
    lighting(p)?;
    materials(p)?;
    render(p)?;
    sensor(p)
}

fn objects(p: &Preset) -> Check {
    let o = &p.objects;
    ordered("objects.targets_per_scene", &o.targets_per_scene)?;
    at_least("objects.targets_per_scene", o.targets_per_scene.min, 1)?;
    let why = "each object of a view holds image-sized masks";
    at_most(
        "objects.targets_per_scene",
        o.targets_per_scene.max,
        MAX_OBJECTS_PER_SCENE,
        why,
    )?;
    ordered("objects.distractors_per_scene", &o.distractors_per_scene)?;
    let n = o.distractors_per_scene.max;
    at_most(
        "objects.distractors_per_scene",
        n,
        MAX_OBJECTS_PER_SCENE,
        why,
    )?;
    for (i, a) in o.select.iter().enumerate() {
        if let Some(j) = o.select[..i].iter().position(|b| b == a) {
            return fail(
                &format!("objects.select[{i}]"),
                format!("{a} is listed twice (also at index {j}); expected each object once"),
            );
        }
    }
    Ok(())
}

fn camera(p: &Preset) -> Check {
    let c = &p.camera;
    if let CameraModel::Custom(k) = &c.intrinsics {
        positive("camera.intrinsics.fx", k.fx)?;
        positive("camera.intrinsics.fy", k.fy)?;
        finite("camera.intrinsics.cx", k.cx)?;
        finite("camera.intrinsics.cy", k.cy)?;
        let sides = ["camera.intrinsics.width", "camera.intrinsics.height"];
        image_size("camera.intrinsics", sides, k.width, k.height)?;
    }
    positive("camera.depth_scale", c.depth_scale)?;
    at_least("camera.views_per_scene", c.views_per_scene, 1)?;
    let why = "views of one scene";
    at_most(
        "camera.views_per_scene",
        c.views_per_scene,
        MAX_VIEWS_PER_SCENE,
        why,
    )?;
    range_positive("camera.distance_mm", &c.distance_mm, true)?;
    let deepest = 65535.0 * c.depth_scale;
    if c.distance_mm.max > deepest {
        return fail(
            "camera.distance_mm",
            format!(
                "max {} mm cannot be stored in a 16-bit depth PNG with depth_scale {} \
                 (at most {deepest} mm); expected a larger depth_scale or a nearer camera",
                c.distance_mm.max, c.depth_scale
            ),
        );
    }
    range_within("camera.elevation_deg", &c.elevation_deg, -90.0, 90.0)?;
    range_within("camera.azimuth_deg", &c.azimuth_deg, -360.0, 360.0)?;
    if c.azimuth_deg.max - c.azimuth_deg.min > 360.0 {
        return fail(
            "camera.azimuth_deg",
            format!(
                "[{}, {}] spans more than 360 degrees; expected a span of at most 360",
                c.azimuth_deg.min, c.azimuth_deg.max
            ),
        );
    }
    range_within("camera.roll_deg", &c.roll_deg, -180.0, 180.0)?;
    at_least("camera.look_at_targets", c.look_at_targets, 1)?;
    non_negative("camera.look_at_jitter_mm", c.look_at_jitter_mm)?;
    non_negative("camera.min_clearance_mm", c.min_clearance_mm)?;
    if c.min_clearance_mm >= c.distance_mm.max {
        return fail(
            "camera.min_clearance_mm",
            format!(
                "{} mm is not below camera.distance_mm max {} mm, so every view would be \
                 rejected; expected a smaller clearance",
                c.min_clearance_mm, c.distance_mm.max
            ),
        );
    }
    Ok(())
}

fn scene(p: &Preset) -> Check {
    let s = &p.scene;
    size_positive("scene.support_size_mm", s.support_size_mm)?;
    if let Some(r) = &s.surface_specular {
        range_within("scene.surface_specular", r, 0.0, 1.0)?;
    }
    if let Some(r) = &s.surface_roughness {
        range_within("scene.surface_roughness", r, 0.0, 1.0)?;
    }
    if s.walls {
        positive("scene.wall_height_mm", s.wall_height_mm)?;
    }
    size_positive("scene.placement_area_mm", s.placement_area_mm)?;
    if s.support != Support::None {
        for i in 0..2 {
            if s.placement_area_mm[i] > s.support_size_mm[i] {
                return fail(
                    &format!("scene.placement_area_mm[{i}]"),
                    format!(
                        "{} mm is larger than scene.support_size_mm[{i}] {} mm; expected the \
                         placement area to fit on the support",
                        s.placement_area_mm[i], s.support_size_mm[i]
                    ),
                );
            }
        }
    }
    if s.placement == Placement::Stable && s.support == Support::None {
        return fail(
            "scene.placement",
            "\"stable\" places objects on the support, but scene.support is \"none\"; \
             expected a support or placement = \"physics\"",
        );
    }
    range_positive(
        "scene.neighbour_distance_mm",
        &s.neighbour_distance_mm,
        false,
    )?;
    at_least("scene.max_tries", s.max_tries, 1)?;
    let ph = &s.physics;
    range_positive("scene.physics.drop_height_mm", &ph.drop_height_mm, false)?;
    range_positive("scene.physics.settle_time_s", &ph.settle_time_s, true)?;
    at_least("scene.physics.substeps", ph.substeps, 1)?;
    at_least("scene.physics.solver_iterations", ph.solver_iterations, 1)?;
    non_negative("scene.physics.friction", ph.friction)?;
    within("scene.physics.damping", ph.damping, 0.0, 1.0)
}

fn lighting(p: &Preset) -> Check {
    let l = &p.lighting;
    ordered("lighting.count", &l.count)?;
    if l.count.min < 1 || l.count.max > 4 {
        return fail(
            "lighting.count",
            format!(
                "[{}, {}]; expected a range within 1..=4 lights",
                l.count.min, l.count.max
            ),
        );
    }
    if l.kinds.is_empty() {
        return fail(
            "lighting.kinds",
            "empty; expected at least one of \"point\", \"area\"",
        );
    }
    for (i, k) in l.kinds.iter().enumerate() {
        if l.kinds[..i].contains(k) {
            return fail(
                &format!("lighting.kinds[{i}]"),
                format!(
                    "\"{}\" is listed twice; expected each kind once",
                    format!("{k:?}").to_lowercase()
                ),
            );
        }
    }
    range_positive("lighting.distance_mm", &l.distance_mm, true)?;
    range_within("lighting.elevation_deg", &l.elevation_deg, -90.0, 90.0)?;
    range_within("lighting.rgb", &l.rgb, 0.0, 1.0)?;
    range_within("lighting.temperature_k", &l.temperature_k, 1000.0, 40000.0)?;
    range_positive("lighting.intensity", &l.intensity, false)?;
    if l.intensity.max <= 0.0 {
        return fail("lighting.intensity", "max 0; expected some light (max > 0)");
    }
    if l.kinds.contains(&LightKind::Area) {
        range_positive("lighting.area_size_mm", &l.area_size_mm, true)?;
    }
    if let Some(c) = &l.ceiling {
        range_positive("lighting.ceiling.height_mm", &c.height_mm, true)?;
        range_positive("lighting.ceiling.size_mm", &c.size_mm, true)?;
        range_positive("lighting.ceiling.intensity", &c.intensity, false)?;
    }
    range_within("lighting.ambient", &l.ambient, 0.0, 1.0)
}

fn materials(p: &Preset) -> Check {
    let m = &p.materials;
    range_within("materials.specular", &m.specular, 0.0, 1.0)?;
    range_within("materials.roughness", &m.roughness, 0.0, 1.0)?;
    range_within("materials.metallic", &m.metallic, 0.0, 1.0)?;
    within("materials.colour_jitter", m.colour_jitter, 0.0, 1.0)?;
    within("materials.brightness_jitter", m.brightness_jitter, 0.0, 1.0)
}

fn render(p: &Preset) -> Check {
    let r = &p.render;
    at_least("render.samples_per_pixel", r.samples_per_pixel, 1)?;
    let why = "a 256 x 256 stratification grid";
    at_most(
        "render.samples_per_pixel",
        r.samples_per_pixel,
        MAX_SAMPLES_PER_PIXEL,
        why,
    )?;
    if !(1..=100).contains(&r.jpeg_quality) {
        return fail(
            "render.jpeg_quality",
            format!("{}; expected 1..=100", r.jpeg_quality),
        );
    }
    non_negative("render.visib_delta_mm", r.visib_delta_mm)?;
    at_least("render.max_depth", r.max_depth, 1)?;
    at_most(
        "render.max_depth",
        r.max_depth,
        super::MAX_PATH_DEPTH,
        "the path tracer's longest path",
    )?;
    if let Some([w, h]) = r.image_size_px {
        let sides = ["render.image_size_px[0]", "render.image_size_px[1]"];
        image_size("render.image_size_px", sides, w, h)?;
        let k = p.camera.intrinsics.intrinsics();
        let expected_h = (k.height as f64 * w as f64 / k.width as f64).round() as u32;
        if expected_h != h {
            return fail(
                "render.image_size_px",
                format!(
                    "[{w}, {h}] does not keep the camera's {}x{} aspect ratio; expected \
                     [{w}, {expected_h}]",
                    k.width, k.height
                ),
            );
        }
    }
    Ok(())
}

fn sensor(p: &Preset) -> Check {
    let d = &p.sensor.depth;
    non_negative("sensor.depth.sigma_at_1m_mm", d.sigma_at_1m_mm)?;
    match (d.noise, d.sigma_at_1m_mm > 0.0) {
        (DepthNoiseModel::None, true) => {
            return fail(
                "sensor.depth.sigma_at_1m_mm",
                format!(
                    "{} has no effect with noise = \"none\"; expected 0, or a noise model",
                    d.sigma_at_1m_mm
                ),
            );
        }
        (m, false) if m != DepthNoiseModel::None => {
            return fail(
                "sensor.depth.sigma_at_1m_mm",
                format!(
                    "0 with noise = \"{}\"; expected a value > 0",
                    format!("{m:?}").to_lowercase()
                ),
            );
        }
        _ => {}
    }
    within(
        "sensor.depth.sigma_z_exponent",
        d.sigma_z_exponent,
        0.0,
        4.0,
    )?;
    non_negative("sensor.depth.lateral_sigma_px", d.lateral_sigma_px)?;
    positive("sensor.depth.grazing_dropout_deg", d.grazing_dropout_deg)?;
    within(
        "sensor.depth.grazing_dropout_deg",
        d.grazing_dropout_deg,
        0.0,
        90.0,
    )?;
    non_negative("sensor.depth.edge_dropout_mm", d.edge_dropout_mm)?;
    within(
        "sensor.depth.dropout_probability",
        d.dropout_probability,
        0.0,
        1.0,
    )?;
    non_negative("sensor.depth.quantisation_mm", d.quantisation_mm)?;
    if let Some(r) = &d.range_mm {
        range_positive("sensor.depth.range_mm", r, false)?;
        if r.max <= 0.0 {
            return fail(
                "sensor.depth.range_mm",
                "max 0 would make all depth missing; expected max > 0",
            );
        }
    }
    let c = &p.sensor.rgb;
    non_negative("sensor.rgb.shot_noise", c.shot_noise)?;
    non_negative("sensor.rgb.read_noise", c.read_noise)?;
    range_positive("sensor.rgb.blur_sigma_px", &c.blur_sigma_px, false)?;
    within(
        "sensor.rgb.exposure_jitter_stops",
        c.exposure_jitter_stops,
        0.0,
        4.0,
    )?;
    finite("sensor.rgb.white_balance_jitter", c.white_balance_jitter)?;
    if !(0.0..1.0).contains(&c.white_balance_jitter) {
        return fail(
            "sensor.rgb.white_balance_jitter",
            format!("{}; expected a value in [0, 1)", c.white_balance_jitter),
        );
    }
    Ok(())
}

/// Resolves `objects.select` against the set's objects, `(BOP obj_id, name)` in catalogue
/// order, and checks the counts against it. Returns the selected indices into `known`.
pub(crate) fn select_objects(p: &Preset, known: &[(u32, &str)]) -> Result<Vec<usize>, FieldError> {
    let o = &p.objects;
    let names = || {
        known
            .iter()
            .map(|(id, n)| format!("{id} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if known.is_empty() {
        return Err(FieldError {
            path: "objects.set".into(),
            message: format!(
                "set \"{}\" holds no objects; expected at least one",
                format!("{:?}", o.set).to_lowercase()
            ),
        });
    }
    let mut chosen = Vec::with_capacity(o.select.len());
    for (i, r) in o.select.iter().enumerate() {
        let path = format!("objects.select[{i}]");
        let index = match r {
            ObjectRef::Name(n) => known.iter().position(|(_, k)| k == n),
            ObjectRef::Id(id) => known.iter().position(|(k, _)| k == id),
        };
        let Some(index) = index else {
            return Err(FieldError {
                path,
                message: format!("unknown object {r}; expected one of: {}", names()),
            });
        };
        if chosen.contains(&index) {
            return Err(FieldError {
                path,
                message: format!(
                    "{r} selects object {} {:?} a second time; expected each object once",
                    known[index].0, known[index].1
                ),
            });
        }
        chosen.push(index);
    }
    if chosen.is_empty() {
        chosen = (0..known.len()).collect();
    }
    let n = chosen.len() as u32;
    if !o.repeats && o.targets_per_scene.max > n {
        return Err(FieldError {
            path: "objects.targets_per_scene".into(),
            message: format!(
                "max {} > the {n} selectable objects, and objects.repeats is false; \
                 expected at most {n} or repeats = true",
                o.targets_per_scene.max
            ),
        });
    }
    if o.distractor_source == DistractorSource::Set && o.distractors_per_scene.max > 0 {
        let spare = known.len() as u32 - n;
        if spare == 0 || (!o.repeats && o.distractors_per_scene.max > spare) {
            return Err(FieldError {
                path: "objects.distractors_per_scene".into(),
                message: format!(
                    "max {} > the {spare} objects of the set left out of objects.select \
                     (distractor_source = \"set\"); expected at most {spare}, or \
                     distractor_source = \"builtin\"",
                    o.distractors_per_scene.max
                ),
            });
        }
    }
    Ok(chosen)
}

/// The 1-based line of the value at `path` (`camera.distance_mm`, `objects.select[2]`) in
/// `text`, if the file spells that field out.
pub(crate) fn line_of(text: &str, path: &str) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut span = root.span();
    let mut value: Option<&toml::Spanned<DeValue>> = None;
    for segment in path.split('.') {
        let (key, indices) = match segment.find('[') {
            Some(i) => (&segment[..i], &segment[i..]),
            None => (segment, ""),
        };
        let table = match value {
            None => root.get_ref(),
            Some(v) => v.get_ref().as_table()?,
        };
        let mut v = table.get(key)?;
        for index in indices.split(['[', ']']).filter(|s| !s.is_empty()) {
            let i: usize = index.parse().ok()?;
            v = v.get_ref().as_array()?.get(i)?;
        }
        span = v.span();
        value = Some(v);
    }
    Some(text[..span.start.min(text.len())].matches('\n').count() + 1)
}
