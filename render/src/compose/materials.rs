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

/// `drawn`, or with `materials.from_file` the mesh file's metallic and roughness where it has
/// them, at glTF's specular level.
pub fn with_file_surface(
    m: &Materials,
    drawn: Material,
    file: &Option<scenes::mesh::SurfaceFactors>,
) -> Material {
    match file {
        Some(f) if m.from_file => Material {
            specular: 0.5,
            roughness: f.roughness,
            metallic: f.metallic,
            ..drawn
        },
        _ => drawn,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::mesh::SurfaceFactors;

    #[test]
    fn from_file_takes_the_files_metallic_and_roughness_where_it_has_them() {
        let drawn = Material {
            specular: 0.9,
            roughness: 0.1,
            tint: Vec3::new(0.9, 1.0, 1.1),
            metallic: 0.3,
        };
        let file = Some(SurfaceFactors {
            metallic: 1.0,
            roughness: 0.6,
        });
        let mut m = Materials::default();
        assert_eq!(
            with_file_surface(&m, drawn, &file),
            drawn,
            "from_file is off"
        );
        m.from_file = true;
        let got = with_file_surface(&m, drawn, &file);
        assert_eq!(
            (got.specular, got.roughness, got.metallic, got.tint),
            (0.5, 0.6, 1.0, drawn.tint)
        );
        assert_eq!(
            with_file_surface(&m, drawn, &None),
            drawn,
            "no file factors"
        );
    }
}
