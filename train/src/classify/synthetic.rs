//! A synthetic classification set for smoke runs, tests and the benchmark: clouds sampled on a
//! sphere, a cube's surface and a cylinder's side, each within the unit sphere, with a random
//! size. Cloud `i` depends only on (seed, i).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::data::{ClassSamples, InMemoryClouds};
use crate::data::seeds::derive_seed;
use crate::error::Result;

/// The synthetic set's classes, in class-id order.
pub const SHAPES: [&str; 3] = ["sphere", "cube", "cylinder"];

/// `per_class` clouds of each of [`SHAPES`], classes interleaved (cloud `i` is of class
/// `i % 3`), `points` points each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyntheticShapes {
    pub per_class: usize,
    pub points: usize,
    pub seed: u64,
}

impl SyntheticShapes {
    /// The cloud of shape `class` (index into [`SHAPES`]) from `seed`.
    pub fn shape(class: usize, points: usize, seed: u64) -> Vec<[f32; 3]> {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let size: f32 = r.random_range(0.7..1.0);
        (0..points)
            .map(|_| {
                let p = match class {
                    0 => sphere_point(&mut r),
                    1 => cube_point(&mut r),
                    _ => cylinder_point(&mut r),
                };
                p.map(|v| v * size)
            })
            .collect()
    }

    /// Every cloud, in memory.
    pub fn build(&self) -> InMemoryClouds {
        let clouds = (0..self.per_class * SHAPES.len())
            .map(|i| {
                let class = i % SHAPES.len();
                let seed = derive_seed(self.seed, &[i as u64]);
                (Self::shape(class, self.points, seed), class)
            })
            .collect();
        InMemoryClouds::new(SHAPES.iter().map(|s| s.to_string()).collect(), clouds)
            .expect("the classes exist")
    }
}

impl ClassSamples for SyntheticShapes {
    fn len(&self) -> usize {
        self.per_class * SHAPES.len()
    }

    fn class_names(&self) -> &[String] {
        static NAMES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
        NAMES.get_or_init(|| SHAPES.iter().map(|s| s.to_string()).collect())
    }

    fn cloud(&self, i: usize) -> Result<(Vec<[f32; 3]>, usize)> {
        let class = i % SHAPES.len();
        let seed = derive_seed(self.seed, &[i as u64]);
        Ok((Self::shape(class, self.points, seed), class))
    }
}

/// Uniform on the unit sphere (normalised Gaussian directions, by rejection near 0).
fn sphere_point(r: &mut ChaCha8Rng) -> [f32; 3] {
    loop {
        let p: [f32; 3] = std::array::from_fn(|_| r.random_range(-1.0..1.0));
        let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        if n > 1e-3 && n <= 1.0 {
            return p.map(|v| v / n);
        }
    }
}

/// Uniform on the surface of the cube of half-side `1 / sqrt(3)` (corners on the unit sphere).
fn cube_point(r: &mut ChaCha8Rng) -> [f32; 3] {
    let h = 1.0 / 3f32.sqrt();
    let face: usize = r.random_range(0..6);
    let mut p: [f32; 3] = std::array::from_fn(|_| r.random_range(-h..h));
    p[face / 2] = if face.is_multiple_of(2) { h } else { -h };
    p
}

/// Uniform on the side of a cylinder along y of radius 0.3 and half-height 0.9.
fn cylinder_point(r: &mut ChaCha8Rng) -> [f32; 3] {
    let angle: f32 = r.random_range(0.0..std::f32::consts::TAU);
    let y: f32 = r.random_range(-0.9..0.9);
    [0.3 * angle.cos(), y, 0.3 * angle.sin()]
}
