//! Per-view lighting from `[lighting]`: 1-4 point or square area lights on a shell around the
//! view's point of interest, with a colour from an RGB range or a colour temperature, an
//! intensity and a grey ambient term.

use glam::{DVec3, Vec3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use scenes::preset::{CeilingLight, LightColour, LightKind, Lighting, Range};

use super::{uniform, uniform_count};
use crate::camera::Camera;
use crate::scene::{Light, LightShape, View};

/// Most lights per view, whatever the preset says.
pub const MAX_LIGHTS: usize = 4;

/// The view of `camera` with its lights around `look_at` (world, mm).
pub fn sample_view_lighting(
    l: &Lighting,
    camera: Camera,
    look_at: DVec3,
    rng: &mut ChaCha8Rng,
) -> View {
    let count = uniform_count(rng, l.count).clamp(1, MAX_LIGHTS);
    let lights = (0..count).map(|_| sample_light(l, look_at, rng)).collect();
    let ambient = Vec3::splat(uniform(rng, l.ambient).clamp(0.0, 1.0) as f32);
    View {
        camera,
        lights,
        ambient,
    }
}

fn sample_light(l: &Lighting, look_at: DVec3, rng: &mut ChaCha8Rng) -> Light {
    let kind = if l.kinds.is_empty() {
        LightKind::Point
    } else {
        l.kinds[rng.random_range(0..l.kinds.len())]
    };
    let distance = uniform(rng, l.distance_mm).abs();
    let elevation = uniform(rng, l.elevation_deg).to_radians();
    let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
    let offset = distance
        * DVec3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        );
    let position = look_at + offset;
    // Both colour models are drawn, so switching between them keeps the other draws.
    let rgb = [0; 3].map(|_| uniform(rng, l.rgb).clamp(0.0, 1.0) as f32);
    let kelvin = uniform(rng, l.temperature_k);
    let colour = match l.colour {
        LightColour::Rgb => Vec3::from_array(rgb),
        LightColour::Temperature => black_body(kelvin),
    };
    let intensity = uniform(rng, l.intensity).max(0.0) as f32;
    let size = uniform(rng, l.area_size_mm).abs() as f32;
    let shape = match kind {
        LightKind::Point => LightShape::Point,
        LightKind::Area => LightShape::Area {
            size_mm: size,
            normal: (-offset).normalize_or(DVec3::NEG_Z).as_vec3(),
        },
    };
    Light {
        position_mm: position.as_vec3(),
        colour,
        intensity,
        shape,
    }
}

/// The ceiling light of one view: a square facing down, centred above the support's origin,
/// its colour from `lighting.rgb`.
pub fn ceiling_light(c: &CeilingLight, l: &Lighting, rng: &mut ChaCha8Rng) -> Light {
    let height = uniform(rng, c.height_mm).abs() as f32;
    let size = uniform(rng, c.size_mm).abs() as f32;
    let intensity = uniform(rng, c.intensity).max(0.0) as f32;
    let colour = Vec3::from_array([0; 3].map(|_| uniform(rng, l.rgb).clamp(0.0, 1.0) as f32));
    Light {
        position_mm: Vec3::new(0.0, 0.0, height),
        colour,
        intensity,
        shape: LightShape::Area {
            size_mm: size,
            normal: Vec3::NEG_Z,
        },
    }
}

/// The linear RGB colour of a black body at `kelvin` (clamped to 1000-40000 K), scaled to a
/// maximum component of 1. Tanner Helland's fit of the CIE 1964 black-body locus in sRGB,
/// decoded to linear.
pub fn black_body(kelvin: f64) -> Vec3 {
    let t = kelvin.clamp(1000.0, 40000.0) / 100.0;
    let r = if t <= 66.0 {
        255.0
    } else {
        329.698_727_446 * (t - 60.0).powf(-0.133_204_759_2)
    };
    let g = if t <= 66.0 {
        99.470_802_586_1 * t.ln() - 161.119_568_166_1
    } else {
        288.122_169_528_3 * (t - 60.0).powf(-0.075_514_849_2)
    };
    let b = if t >= 66.0 {
        255.0
    } else if t <= 19.0 {
        0.0
    } else {
        138.517_731_223_1 * (t - 10.0).ln() - 305.044_792_730_7
    };
    let lin = |c: f64| {
        let s = (c / 255.0).clamp(0.0, 1.0);
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    let c = DVec3::new(lin(r), lin(g), lin(b));
    (c / c.max_element().max(1e-9)).as_vec3()
}

/// Whether `x` lies in `r` up to round-off.
pub fn in_range(x: f64, r: Range<f64>) -> bool {
    let eps = 1e-6 * (1.0 + r.min.abs().max(r.max.abs()));
    x >= r.min.min(r.max) - eps && x <= r.max.max(r.min) + eps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn black_body_is_warm_when_cold_and_blue_when_hot() {
        let warm = black_body(3000.0);
        let cool = black_body(9000.0);
        assert_eq!(warm.max_element(), 1.0);
        assert!(warm.x > warm.y && warm.y > warm.z, "{warm}");
        assert!(cool.z > cool.x, "{cool}");
        let white = black_body(6600.0);
        assert!(white.min_element() > 0.9, "{white}");
    }
}
