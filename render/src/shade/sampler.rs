//! Per-pixel random numbers that do not depend on thread scheduling.
//!
//! Shading needs a few random numbers per pixel sample (the jittered position, points on area
//! lights, AO directions). Seeding a ChaCha stream per pixel would cost more than the shading
//! itself, so each (seed, pixel, sample) triple is hashed into the state of a SplitMix64
//! sequence: the numbers of a pixel depend only on that triple, never on which thread or in
//! which order pixels are shaded. The run-wide seed itself comes from the ChaCha-derived
//! per-view seed the caller passes in.

use glam::Vec2;

pub use crate::compose::rng::mix64;

/// A hash of three words; distinct triples give unrelated outputs.
#[inline]
pub fn hash3(a: u64, b: u64, c: u64) -> u64 {
    mix64(mix64(mix64(a ^ 0x9e37_79b9_7f4a_7c15) ^ b) ^ c.wrapping_mul(0xd6e8_feb8_6659_fd93))
}

/// A stream of uniform numbers for one pixel sample.
#[derive(Debug, Clone)]
pub struct Sampler {
    state: u64,
}

impl Sampler {
    /// The stream of sample `sample` of pixel `pixel` (row-major index) under `seed`.
    #[inline]
    pub fn new(seed: u64, pixel: u64, sample: u64) -> Sampler {
        Sampler {
            state: hash3(seed, pixel, sample),
        }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)` (24 random bits, so exactly representable).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }

    /// A standard normal number (Box-Muller, the second of the pair discarded).
    #[inline]
    pub fn gaussian(&mut self) -> f64 {
        self.gaussian_pair().0
    }

    /// Two independent standard normal numbers (Box-Muller).
    #[inline]
    pub fn gaussian_pair(&mut self) -> (f64, f64) {
        // 1 - u lies in (0, 1], so the logarithm is finite.
        let r = (-2.0 * (1.0 - self.next_f64()).ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * self.next_f64()).sin_cos();
        (r * c, r * s)
    }
}

/// The shape `(columns, rows)` of the stratification grid for `count` strata: the most
/// nearly square grid with at least `count` cells.
#[inline]
pub fn strata_grid(count: u32) -> (u32, u32) {
    let count = count.max(1);
    let cols = (count as f64).sqrt().ceil() as u32;
    (cols, count.div_ceil(cols))
}

/// A point in `[0, 1)^2` in stratum `index` of `count` (row-major cells of
/// [`strata_grid`]), jittered inside its cell by `jitter` in `[0, 1)^2`.
#[inline]
pub fn stratified(index: u32, count: u32, jitter: Vec2) -> Vec2 {
    let (cols, rows) = strata_grid(count);
    let index = index % (cols * rows);
    let cell = Vec2::new((index % cols) as f32, (index / cols) as f32);
    ((cell + jitter) / Vec2::new(cols as f32, rows as f32)).min(Vec2::splat(1.0 - f32::EPSILON))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| Sampler::new(1, 2, 3).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(
            Sampler::new(1, 2, 3).next_u64(),
            Sampler::new(1, 3, 2).next_u64()
        );
        assert_ne!(
            Sampler::new(1, 2, 3).next_u64(),
            Sampler::new(2, 2, 3).next_u64()
        );
    }

    #[test]
    fn uniform_and_gaussian_moments() {
        let mut s = Sampler::new(7, 0, 0);
        let n = 20000;
        let mean = (0..n).map(|_| s.next_f32() as f64).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
        let g: Vec<f64> = (0..n / 2)
            .flat_map(|_| {
                let (a, b) = s.gaussian_pair();
                [a, b]
            })
            .collect();
        let m = g.iter().sum::<f64>() / n as f64;
        let var = g.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        assert!(
            m.abs() < 0.03 && (var.sqrt() - 1.0).abs() < 0.03,
            "{m} {var}"
        );
        // The two halves of a pair are uncorrelated.
        let cov = g.chunks(2).map(|p| p[0] * p[1]).sum::<f64>() / (n / 2) as f64;
        assert!(cov.abs() < 0.03, "{cov}");
    }

    #[test]
    fn strata_cover_the_square_once() {
        let count = 9;
        let mut seen = [false; 9];
        for i in 0..count {
            let p = stratified(i, count, Vec2::splat(0.5));
            let cell = (p.x * 3.0) as usize + 3 * (p.y * 3.0) as usize;
            assert!(!seen[cell]);
            seen[cell] = true;
        }
        assert_eq!(strata_grid(5), (3, 2));
    }
}
