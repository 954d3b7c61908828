//! Per-object materials drawn from `[materials]`: specular weight, roughness and a colour
//! tint (one brightness factor times one factor per channel), and the path tracer's metallic.

use glam::Vec3;
use rand_chacha::ChaCha8Rng;
use scenes::preset::{Materials, Range};

use super::uniform;
pub use crate::scene::Material;

/// One object's material.
pub fn sample(m: &Materials, rng: &mut ChaCha8Rng) -> Material {
    let specular = uniform(rng, m.specular).clamp(0.0, 1.0) as f32;
    let roughness = uniform(rng, m.roughness).clamp(0.0, 1.0) as f32;
    let jitter = |rng: &mut ChaCha8Rng, j: f64| {
        let j = j.clamp(0.0, 1.0);
        uniform(rng, Range::new(1.0 - j, 1.0 + j)) as f32
    };
    let brightness = jitter(rng, m.brightness_jitter);
    let channels = Vec3::new(
        jitter(rng, m.colour_jitter),
        jitter(rng, m.colour_jitter),
        jitter(rng, m.colour_jitter),
    );
    Material {
        specular,
        roughness,
        tint: channels * brightness,
        metallic: 0.0,
    }
}

/// One object's metallic, drawn from its own stream (see `materials.metallic`).
pub fn metallic(m: &Materials, rng: &mut ChaCha8Rng) -> f32 {
    uniform(rng, m.metallic).clamp(0.0, 1.0) as f32
}
