//! The sensor RGB image: the linear render with the camera effects of `[sensor.rgb]`.
//!
//! In the order a camera applies them: exposure (a gain of `2^u`, `u` uniform in
//! `± exposure_jitter_stops`), optical blur (Gaussian, sigma drawn from `blur_sigma_px`),
//! sensor noise (Gaussian with variance `shot_noise * I + read_noise^2`, per channel, on the
//! linear intensity `I` in 0-1 units), then white balance (each channel's gain uniform in
//! `1 ± white_balance_jitter`). Noise may push values below 0 or above 1; tone mapping clips.
//! The per-image draws come from a ChaCha8 stream of `seed`, the per-pixel noise from hashes
//! of (seed, pixel). Ground truth is untouched: only the returned image changes.

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use scenes::preset::RgbSensor;
use scenes::{Error, Result};

use super::check;
use crate::shade::sampler::{Sampler, hash3};

/// Separates this module's random numbers from other users of the same view seed.
const PURPOSE: u64 = 0x7267_625f_6e6f_6973;
/// Blur kernels are cut at this many sigmas.
const KERNEL_SIGMAS: f64 = 3.0;
/// The largest kernel radius, pixels (sigma 10), so a wild preset cannot stall a frame.
const MAX_RADIUS: usize = 30;

fn validate(s: &RgbSensor) -> Result<()> {
    check("rgb.shot_noise", s.shot_noise, 0.0)?;
    check("rgb.read_noise", s.read_noise, 0.0)?;
    check("rgb.blur_sigma_px.min", s.blur_sigma_px.min, 0.0)?;
    check(
        "rgb.blur_sigma_px.max",
        s.blur_sigma_px.max,
        s.blur_sigma_px.min,
    )?;
    check("rgb.exposure_jitter_stops", s.exposure_jitter_stops, 0.0)?;
    check("rgb.white_balance_jitter", s.white_balance_jitter, 0.0)?;
    if s.white_balance_jitter >= 1.0 {
        return Err(Error::Invalid(format!(
            "sensor parameter rgb.white_balance_jitter must be in [0, 1), got {}",
            s.white_balance_jitter
        )));
    }
    Ok(())
}

/// Uniform in `[lo, hi]` (exactly `lo` when the range is empty).
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// The sensor image (linear RGB, row-major) of the linear render `linear` of `width x
/// height` pixels. With a clean `sensor` this is `linear` unchanged. Deterministic from `seed`.
pub fn noisy_rgb(
    linear: &[Vec3],
    width: u32,
    height: u32,
    sensor: &RgbSensor,
    seed: u64,
) -> Result<Vec<Vec3>> {
    validate(sensor)?;
    let (w, h) = (width as usize, height as usize);
    if linear.len() != w * h {
        return Err(Error::Invalid(format!(
            "RGB buffer of {} pixels for a {width}x{height} image",
            linear.len()
        )));
    }
    if sensor.is_clean() || w == 0 || h == 0 {
        return Ok(linear.to_vec());
    }
    let seed = hash3(seed, PURPOSE, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Always the same draws in the same order, whichever effects are on.
    let blur = uniform(&mut rng, sensor.blur_sigma_px.min, sensor.blur_sigma_px.max);
    let stops = uniform(
        &mut rng,
        -sensor.exposure_jitter_stops,
        sensor.exposure_jitter_stops,
    );
    let wb: [f64; 3] = std::array::from_fn(|_| {
        1.0 + uniform(
            &mut rng,
            -sensor.white_balance_jitter,
            sensor.white_balance_jitter,
        )
    });
    let gain = 2f64.powf(stops) as f32;
    let mut img: Vec<Vec3> = linear.iter().map(|c| *c * gain).collect();
    if blur > 0.0 {
        img = gaussian_blur(&img, w, h, blur);
    }
    let (a, b2) = (sensor.shot_noise, sensor.read_noise * sensor.read_noise);
    let wb = Vec3::new(wb[0] as f32, wb[1] as f32, wb[2] as f32);
    img.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        for (u, px) in row.iter_mut().enumerate() {
            let mut s = Sampler::new(seed, (v * w + u) as u64, 0);
            let ((nr, ng), nb) = (s.gaussian_pair(), s.gaussian());
            let noisy = |x: f32, n: f64| {
                let sd = (a * (x as f64).max(0.0) + b2).sqrt();
                (x as f64 + sd * n) as f32
            };
            *px = Vec3::new(noisy(px.x, nr), noisy(px.y, ng), noisy(px.z, nb)) * wb;
        }
    });
    Ok(img)
}

/// Separable Gaussian blur with clamped borders.
fn gaussian_blur(img: &[Vec3], w: usize, h: usize, sigma: f64) -> Vec<Vec3> {
    let radius = ((KERNEL_SIGMAS * sigma).ceil() as usize).min(MAX_RADIUS);
    if radius == 0 {
        return img.to_vec();
    }
    let mut kernel: Vec<f32> = (0..=2 * radius)
        .map(|i| {
            let x = i as f64 - radius as f64;
            (-x * x / (2.0 * sigma * sigma)).exp() as f32
        })
        .collect();
    let total: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let mut across = vec![Vec3::ZERO; img.len()];
    across
        .par_chunks_mut(w)
        .zip(img.par_chunks(w))
        .for_each(|(out, row)| {
            for (x, o) in out.iter_mut().enumerate() {
                *o = kernel.iter().enumerate().fold(Vec3::ZERO, |acc, (k, wt)| {
                    acc + row[clamp(x as isize + k as isize - radius as isize, w)] * *wt
                });
            }
        });
    let mut out = vec![Vec3::ZERO; img.len()];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (k, wt) in kernel.iter().enumerate() {
            let src = clamp(y as isize + k as isize - radius as isize, h);
            let line = &across[src * w..(src + 1) * w];
            for (o, c) in row.iter_mut().zip(line) {
                *o += *c * *wt;
            }
        }
    });
    out
}
