//! Random procedural textures for the support and walls: wood planks, tiles, coloured noise,
//! stripes and checkers, in random colours. Colourful variety of the background is what
//! keeps a network trained on synthetic images from keying on it (domain randomisation).
//!
//! Every texture tiles seamlessly (its patterns have whole periods across the image and its
//! noise lattice wraps), so a surface repeats it with UVs beyond [0, 1].

use std::sync::Arc;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use scenes::mesh::Texture;

use super::rng::hash;

/// Texture side, pixels.
pub const SIZE: u32 = 256;

/// The kinds of pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pattern {
    Wood,
    Tiles,
    Noise,
    Stripes,
    Checker,
}

const PATTERNS: [Pattern; 5] = [
    Pattern::Wood,
    Pattern::Tiles,
    Pattern::Noise,
    Pattern::Stripes,
    Pattern::Checker,
];

type Rgb = [f32; 3];

/// A random texture: pattern, colours and scales from `rng`.
pub fn random_texture(rng: &mut ChaCha8Rng) -> (Pattern, Arc<Texture>) {
    let pattern = PATTERNS[rng.random_range(0..PATTERNS.len())];
    let seed: u64 = rng.random();
    let palette: Vec<Rgb> = (0..3).map(|_| random_colour(rng)).collect();
    let count = rng.random_range(2..=8u32) as f32;
    let warp = rng.random_range(0.0..1.0f32);
    let (a, b) = (
        rng.random_range(0..=3i32) as f32,
        rng.random_range(1..=4i32) as f32,
    );
    let n = SIZE as f32;
    let image = image::RgbImage::from_fn(SIZE, SIZE, |x, y| {
        let (u, v) = ((x as f32 + 0.5) / n, (y as f32 + 0.5) / n);
        let c = match pattern {
            Pattern::Wood => wood(seed, u, v, count, &palette),
            Pattern::Tiles => tiles(seed, u, v, count, &palette),
            Pattern::Noise => {
                let t = fbm(seed, u, v, 4 + (count as u32 % 4), 4);
                let t2 = fbm(seed ^ 1, u, v, 2, 3);
                mix(mix(palette[0], palette[1], t), palette[2], t2 * warp)
            }
            Pattern::Stripes => {
                let s = fract(a * u + b * v + 0.05 * warp * fbm(seed, u, v, 8, 2));
                palette[(s * (2.0 + warp)).floor() as usize % 3]
            }
            Pattern::Checker => {
                let k = ((u * count).floor() + (v * count).floor()) as i32;
                let grain = 0.9 + 0.2 * fbm(seed, u, v, 16, 2);
                scale(palette[(k & 1) as usize], grain)
            }
        };
        image::Rgb(c.map(|c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8))
    });
    (pattern, Arc::new(Texture { image }))
}

/// A plain grey texture (`random_texture = false`).
pub fn plain_grey() -> Arc<Texture> {
    Arc::new(Texture {
        image: image::RgbImage::from_pixel(1, 1, image::Rgb([128, 128, 128])),
    })
}

/// Planks along v with grain rings; `count` planks per tile.
fn wood(seed: u64, u: f32, v: f32, count: f32, palette: &[Rgb]) -> Rgb {
    let plank = (u * count).floor();
    let shade = 0.75 + 0.5 * lattice(seed ^ 7, plank as i32, 0);
    let rings = fract(v * 3.0 + 2.0 * fbm(seed, u, v, 4, 3) + plank * 0.37);
    let grain = (rings * std::f32::consts::TAU).sin() * 0.5 + 0.5;
    let gap = fract(u * count) < 0.03;
    // Wood is brown whatever the palette says; the palette only tints it.
    let light = mix([0.62, 0.44, 0.26], palette[0], 0.25);
    let dark = mix([0.35, 0.22, 0.12], palette[1], 0.15);
    let c = scale(mix(dark, light, grain.powf(1.5)), shade);
    if gap { scale(c, 0.4) } else { c }
}

/// A grid of `count` x `count` tiles with grout lines, each tile slightly different.
fn tiles(seed: u64, u: f32, v: f32, count: f32, palette: &[Rgb]) -> Rgb {
    let (fu, fv) = (fract(u * count), fract(v * count));
    let grout = 0.04;
    if fu < grout || fv < grout {
        return palette[2];
    }
    let (i, j) = ((u * count).floor() as i32, (v * count).floor() as i32);
    let pick = lattice(seed, i, j);
    let base = if pick < 0.5 { palette[0] } else { palette[1] };
    scale(
        base,
        0.85 + 0.3 * lattice(seed ^ 3, i, j) + 0.1 * fbm(seed, u, v, 32, 2),
    )
}

/// A colour with random hue, medium-to-high saturation and value, as 0..1 sRGB.
fn random_colour(rng: &mut ChaCha8Rng) -> Rgb {
    let h = rng.random_range(0.0..6.0f32);
    let s = rng.random_range(0.1..0.9f32);
    let v = rng.random_range(0.25..0.95f32);
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

/// Value noise at (u, v) on a lattice of `period` cells per tile (wrapping), in [0, 1].
fn value_noise(seed: u64, u: f32, v: f32, period: u32) -> f32 {
    let p = period.max(1) as i32;
    let (x, y) = (u * p as f32, v * p as f32);
    let (x0, y0) = (x.floor(), y.floor());
    let (tx, ty) = (smooth(x - x0), smooth(y - y0));
    let (i, j) = (x0 as i32, y0 as i32);
    let at = |di: i32, dj: i32| lattice(seed, (i + di).rem_euclid(p), (j + dj).rem_euclid(p));
    let top = at(0, 0) + (at(1, 0) - at(0, 0)) * tx;
    let bottom = at(0, 1) + (at(1, 1) - at(0, 1)) * tx;
    top + (bottom - top) * ty
}

/// Fractal sum of `octaves` of value noise, starting at `period` cells per tile, in [0, 1].
fn fbm(seed: u64, u: f32, v: f32, period: u32, octaves: u32) -> f32 {
    let (mut sum, mut weight, mut total) = (0.0, 1.0, 0.0);
    for o in 0..octaves {
        sum += weight * value_noise(seed.wrapping_add(o as u64), u, v, period << o);
        total += weight;
        weight *= 0.5;
    }
    sum / total
}

/// A pseudo-random value in [0, 1) per lattice point.
fn lattice(seed: u64, i: i32, j: i32) -> f32 {
    (hash(&[seed, i as u64, j as u64]) >> 40) as f32 / (1u64 << 24) as f32
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

fn fract(x: f32) -> f32 {
    x - x.floor()
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
}

fn scale(a: Rgb, s: f32) -> Rgb {
    a.map(|c| c * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn textures_tile_and_vary() {
        let mut kinds = std::collections::BTreeSet::new();
        let mut means = Vec::new();
        for seed in 0..12 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (kind, tex) = random_texture(&mut rng);
            kinds.insert(format!("{kind:?}"));
            let img = &tex.image;
            assert_eq!(img.dimensions(), (SIZE, SIZE));
            let mean: Vec<f64> = (0..3)
                .map(|k| img.pixels().map(|p| p.0[k] as f64).sum::<f64>() / img.len() as f64 * 3.0)
                .collect();
            means.push(mean);
        }
        assert!(kinds.len() >= 3, "{kinds:?}");
        // Colours differ between textures.
        let spread = means.iter().map(|m| m[0] - m[2]).fold(f64::NAN, f64::max)
            - means.iter().map(|m| m[0] - m[2]).fold(f64::NAN, f64::min);
        assert!(spread > 30.0, "{means:?}");
        // Noise wraps: value at u = 1 equals value at u = 0.
        assert!((value_noise(5, 0.0, 0.3, 4) - value_noise(5, 1.0, 0.3, 4)).abs() < 1e-6);
    }
}
