//! Environment lights: radiance from every direction of a latitude-longitude (equirectangular)
//! map, or a constant, with importance sampling proportional to each texel's luminance times
//! its solid angle: a texel is drawn with that probability (its row, then its column), then a
//! direction uniformly over its solid angle, so the density is constant over a texel and has
//! no `1 / sin θ` spike at the poles.
//!
//! The map's frame is the world's, +Z up: texel column `u` is the azimuth `φ = 2π u` from +X
//! towards +Y, row `v` the polar angle `θ = π v` from +Z, so row 0 is the zenith.

use std::f32::consts::PI;
use std::path::Path;

use glam::Vec3;
use scenes::{Error, Result};

use super::principled::luminance;

/// The largest map side read (a 16k x 8k map holds 1.6 GB of linear RGB f32).
pub const MAX_MAP_SIDE: usize = 16_384;

/// A discrete distribution over `n` cells by weight, with the position inside the drawn cell.
#[derive(Debug, Clone)]
struct Discrete {
    /// Cell weights (non-negative).
    weights: Vec<f64>,
    /// `cdf[i]` = share of the total below cell `i`; `cdf[n] = 1`.
    cdf: Vec<f64>,
    total: f64,
}

impl Discrete {
    fn new(weights: Vec<f64>) -> Discrete {
        let n = weights.len();
        let mut cdf = vec![0f64; n + 1];
        for i in 0..n {
            cdf[i + 1] = cdf[i] + weights[i];
        }
        let total = cdf[n];
        for (i, c) in cdf.iter_mut().enumerate() {
            // No weight anywhere: every cell equally likely.
            *c = if total > 0.0 {
                *c / total
            } else {
                i as f64 / n as f64
            };
        }
        Discrete {
            weights,
            cdf,
            total,
        }
    }

    /// The probability of cell `i`.
    fn probability(&self, i: usize) -> f64 {
        if self.total > 0.0 {
            self.weights[i] / self.total
        } else {
            1.0 / self.weights.len() as f64
        }
    }

    /// The cell drawn with `u` in `[0, 1)` and `u`'s position inside it, in `[0, 1)`.
    fn sample(&self, u: f32) -> (usize, f32) {
        let u = f64::from(u);
        let n = self.weights.len();
        // The last cell whose cdf is at most u: cells of zero weight are never drawn.
        let i = self
            .cdf
            .partition_point(|&c| c <= u)
            .saturating_sub(1)
            .min(n - 1);
        let width = self.cdf[i + 1] - self.cdf[i];
        let t = if width > 0.0 {
            (u - self.cdf[i]) / width
        } else {
            0.5
        };
        (i, (t as f32).clamp(0.0, 1.0 - f32::EPSILON))
    }
}

/// One drawn direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvironmentSample {
    pub direction: Vec3,
    pub radiance: Vec3,
    /// Per steradian.
    pub pdf: f32,
}

/// An environment light.
#[derive(Debug, Clone)]
pub struct EnvironmentMap {
    width: usize,
    height: usize,
    /// Linear RGB radiance, row-major, row 0 at the zenith.
    texels: Vec<Vec3>,
    /// Over rows, weighted by each row's luminance times solid angle.
    rows: Discrete,
    /// Over the columns of each row, by luminance.
    columns: Vec<Discrete>,
}

impl EnvironmentMap {
    /// The same radiance from every direction.
    pub fn constant(radiance: Vec3) -> EnvironmentMap {
        EnvironmentMap::from_texels(1, 1, vec![radiance]).expect("one finite texel")
    }

    /// A `width x height` map of linear RGB radiance, row-major from the zenith. Negative and
    /// non-finite radiance is an error.
    pub fn from_texels(width: usize, height: usize, texels: Vec<Vec3>) -> Result<EnvironmentMap> {
        if width == 0 || height == 0 || texels.len() != width * height {
            return Err(Error::Invalid(format!(
                "environment map: {} texels for {width}x{height}; expected a non-empty image",
                texels.len()
            )));
        }
        if let Some(i) = texels
            .iter()
            .position(|t| !t.is_finite() || t.min_element() < 0.0)
        {
            return Err(Error::Invalid(format!(
                "environment map: texel ({}, {}) is {}; expected finite radiance >= 0",
                i % width,
                i / width,
                texels[i]
            )));
        }
        let columns: Vec<Discrete> = (0..height)
            .map(|y| {
                Discrete::new(
                    texels[y * width..(y + 1) * width]
                        .iter()
                        .map(|&t| f64::from(luminance(t)))
                        .collect(),
                )
            })
            .collect();
        let rows = Discrete::new(
            (0..height)
                .map(|y| columns[y].total * row_solid_angle(y, height))
                .collect(),
        );
        Ok(EnvironmentMap {
            width,
            height,
            texels,
            rows,
            columns,
        })
    }

    /// Reads the first RGB(A) layer of an OpenEXR file as linear radiance (alpha ignored).
    pub fn read_exr(path: &Path) -> Result<EnvironmentMap> {
        let (w, h) = scenes::bop::exr_file::layer_size(path, MAX_MAP_SIDE)?;
        let image = exr::prelude::read_first_rgba_layer_from_file(
            path,
            |size, _| (size.width(), vec![Vec3::ZERO; size.width() * size.height()]),
            |(width, px): &mut (usize, Vec<Vec3>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * *width + pos.x()] = Vec3::new(r, g, b);
            },
        )
        .map_err(|e| Error::format(path, "EXR", e.to_string()))?;
        let (_, texels) = image.layer_data.channel_data.pixels;
        EnvironmentMap::from_texels(w, h, texels)
            .map_err(|e| Error::format(path, "pixels", e.to_string()))
    }

    /// The map's texel coordinates `(u, v)` in `[0, 1)^2` of a unit direction.
    fn uv(dir: Vec3) -> (f32, f32) {
        let theta = dir.z.clamp(-1.0, 1.0).acos();
        let mut phi = dir.y.atan2(dir.x);
        if phi < 0.0 {
            phi += 2.0 * PI;
        }
        (
            (phi / (2.0 * PI)).min(1.0 - f32::EPSILON),
            (theta / PI).min(1.0 - f32::EPSILON),
        )
    }

    fn texel(&self, u: f32, v: f32) -> (usize, usize) {
        (
            ((u * self.width as f32) as usize).min(self.width - 1),
            ((v * self.height as f32) as usize).min(self.height - 1),
        )
    }

    /// The radiance arriving from unit direction `dir` (nearest texel).
    pub fn radiance(&self, dir: Vec3) -> Vec3 {
        let (u, v) = Self::uv(dir);
        let (x, y) = self.texel(u, v);
        self.texels[y * self.width + x]
    }

    /// The density of [`EnvironmentMap::sample`] at unit direction `dir`, per steradian.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        let (u, v) = Self::uv(dir);
        let (x, y) = self.texel(u, v);
        let omega = row_solid_angle(y, self.height) / self.width as f64;
        (self.rows.probability(y) * self.columns[y].probability(x) / omega) as f32
    }

    /// A direction drawn with `u` in `[0, 1)^2`, with its radiance and density.
    pub fn sample(&self, u: [f32; 2]) -> Option<EnvironmentSample> {
        let (y, tv) = self.rows.sample(u[1]);
        let (x, tu) = self.columns[y].sample(u[0]);
        // Uniform over the texel's solid angle: φ uniform, cos θ uniform between its rows.
        let (c0, c1) = row_cosines(y, self.height);
        let cos = c0 + (c1 - c0) * f64::from(tv);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let phi = 2.0 * std::f64::consts::PI * (x as f64 + f64::from(tu)) / self.width as f64;
        let direction = Vec3::new(
            (sin * phi.cos()) as f32,
            (sin * phi.sin()) as f32,
            cos as f32,
        );
        let omega = row_solid_angle(y, self.height) / self.width as f64;
        let pdf = (self.rows.probability(y) * self.columns[y].probability(x) / omega) as f32;
        (pdf > 0.0).then_some(EnvironmentSample {
            direction,
            radiance: self.texels[y * self.width + x],
            pdf,
        })
    }
}

/// `cos θ` at the top and the bottom edge of row `y` of `height`.
fn row_cosines(y: usize, height: usize) -> (f64, f64) {
    let t = |k: usize| (std::f64::consts::PI * k as f64 / height as f64).cos();
    (t(y), t(y + 1))
}

/// The solid angle of row `y` of `height` over the full circle of azimuths.
fn row_solid_angle(y: usize, height: usize) -> f64 {
    let (c0, c1) = row_cosines(y, height);
    2.0 * std::f64::consts::PI * (c0 - c1)
}
