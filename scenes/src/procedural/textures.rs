//! A small painter for the procedural textures: fills, bands, checkers, text-like blocks,
//! speckle, wood grain and discs, all addressed by rectangles of texture space so a shape's
//! painting and its UV layout use the same numbers. Every random choice comes from the
//! canvas's seeded generator, so a texture is the same to the byte on every run.

use image::{Rgb, RgbImage};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::builder::UvRect;
use crate::mesh::Texture;

pub(crate) type Rgb8 = [u8; 3];

pub(crate) struct Canvas {
    img: RgbImage,
    rng: ChaCha8Rng,
}

/// `c` scaled by `f` (brightness), saturating.
pub(crate) fn shade(c: Rgb8, f: f32) -> Rgb8 {
    c.map(|v| (v as f32 * f).round().clamp(0.0, 255.0) as u8)
}

fn mix(a: Rgb8, b: Rgb8, t: f32) -> Rgb8 {
    let t = t.clamp(0.0, 1.0);
    std::array::from_fn(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * t).round() as u8)
}

impl Canvas {
    pub fn new(width: u32, height: u32, seed: u64) -> Self {
        Canvas {
            img: RgbImage::new(width, height),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The pixel rectangle `[x0, x1) x [y0, y1)` of `r`, at least one pixel.
    fn px(&self, r: UvRect) -> (u32, u32, u32, u32) {
        let (w, h) = self.img.dimensions();
        let cx = |u: f32| ((u * w as f32).round().max(0.0) as u32).min(w);
        let cy = |v: f32| ((v * h as f32).round().max(0.0) as u32).min(h);
        let (x0, y0) = (cx(r.u0.min(r.u1)), cy(r.v0.min(r.v1)));
        let (x1, y1) = (cx(r.u0.max(r.u1)), cy(r.v0.max(r.v1)));
        (x0, y0, x1.max(x0 + 1).min(w), y1.max(y0 + 1).min(h))
    }

    /// Calls `f(s, t, old)` for every pixel of `r` (`s`, `t` the pixel centre's fractions of
    /// the rectangle) and stores what it returns.
    pub fn paint(&mut self, r: UvRect, mut f: impl FnMut(f32, f32, Rgb8) -> Rgb8) {
        let (x0, y0, x1, y1) = self.px(r);
        for y in y0..y1 {
            for x in x0..x1 {
                let s = (x - x0) as f32 + 0.5;
                let t = (y - y0) as f32 + 0.5;
                let old = self.img.get_pixel(x, y).0;
                let new = f(s / (x1 - x0) as f32, t / (y1 - y0) as f32, old);
                self.img.put_pixel(x, y, Rgb(new));
            }
        }
    }

    pub fn fill(&mut self, r: UvRect, c: Rgb8) {
        self.paint(r, |_, _, _| c);
    }

    /// Horizontal bands: `(t0, t1, colour)` in fractions of `r`'s height.
    pub fn bands(&mut self, r: UvRect, bands: &[(f32, f32, Rgb8)]) {
        for &(t0, t1, c) in bands {
            self.fill(r.sub(0.0, t0, 1.0, t1), c);
        }
    }

    /// `nu` by `nv` checker of `a` and `b`.
    pub fn checker(&mut self, r: UvRect, nu: u32, nv: u32, a: Rgb8, b: Rgb8) {
        self.paint(r, |s, t, _| {
            let odd = ((s * nu as f32) as u32 + (t * nv as f32) as u32) % 2 == 1;
            if odd { b } else { a }
        });
    }

    /// `lines` rows of word-like blocks of random widths, like small print.
    pub fn text(&mut self, r: UvRect, lines: u32, c: Rgb8) {
        let pitch = 1.0 / lines as f32;
        for line in 0..lines {
            let t0 = line as f32 * pitch + 0.2 * pitch;
            let t1 = t0 + 0.55 * pitch;
            let mut s = self.rng.random_range(0.0..0.08);
            let end = 1.0 - self.rng.random_range(0.0..0.3);
            while s < end {
                let w = self.rng.random_range(0.04..0.16f32).min(end - s);
                self.fill(r.sub(s, t0, s + w, t1), c);
                s += w + self.rng.random_range(0.02..0.04);
            }
        }
    }

    /// `count` dots of `c`, radius in pixels drawn from `radius`.
    pub fn speckle(&mut self, r: UvRect, count: u32, radius: (f32, f32), c: Rgb8) {
        let (x0, y0, x1, y1) = self.px(r);
        for _ in 0..count {
            let cx = self.rng.random_range(x0 as f32..x1 as f32);
            let cy = self.rng.random_range(y0 as f32..y1 as f32);
            let rad = self.rng.random_range(radius.0..radius.1);
            let alpha = self.rng.random_range(0.5..1.0f32);
            let (lx, hx) = (
                (cx - rad).max(x0 as f32) as u32,
                (cx + rad).min(x1 as f32) as u32,
            );
            let (ly, hy) = (
                (cy - rad).max(y0 as f32) as u32,
                (cy + rad).min(y1 as f32) as u32,
            );
            for y in ly..hy.max(ly) {
                for x in lx..hx.max(lx) {
                    let d = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt();
                    if d <= rad {
                        let old = self.img.get_pixel(x, y).0;
                        self.img.put_pixel(x, y, Rgb(mix(old, c, alpha)));
                    }
                }
            }
        }
    }

    /// Per-pixel brightness jitter of up to `amount` (a fraction), for a matte, printed look.
    pub fn grain(&mut self, r: UvRect, amount: f32) {
        let (x0, y0, x1, y1) = self.px(r);
        for y in y0..y1 {
            for x in x0..x1 {
                let f = 1.0 + self.rng.random_range(-amount..amount);
                let old = self.img.get_pixel(x, y).0;
                self.img.put_pixel(x, y, Rgb(shade(old, f)));
            }
        }
    }

    /// Wood: growth rings around an off-image pith, warped by a few seeded waves, running
    /// along `t`.
    pub fn wood(&mut self, r: UvRect, light: Rgb8, dark: Rgb8) {
        let waves: Vec<(f32, f32, f32)> = (0..4)
            .map(|_| {
                (
                    self.rng.random_range(1.0..6.0),
                    self.rng.random_range(0.0..std::f32::consts::TAU),
                    self.rng.random_range(0.01..0.04),
                )
            })
            .collect();
        let pith = self.rng.random_range(-0.6..-0.2f32);
        self.paint(r, |s, t, _| {
            let warp: f32 = waves
                .iter()
                .map(|(f, p, a)| a * (f * t * 6.0 + p).sin())
                .sum();
            let d = (s - pith + warp).abs();
            let ring = (d * 9.0).fract();
            mix(light, dark, (ring * 2.0 - 1.0).abs().powi(6))
        });
    }

    /// A filled ellipse centred at `(s, t)` with radii `(rs, rt)`, in fractions of `r`.
    pub fn disc(&mut self, r: UvRect, centre: (f32, f32), radii: (f32, f32), c: Rgb8) {
        self.paint(r, |s, t, old| {
            let ds = (s - centre.0) / radii.0;
            let dt = (t - centre.1) / radii.1;
            if ds * ds + dt * dt <= 1.0 { c } else { old }
        });
    }

    /// Makes `r` point-symmetric: each pixel of its second half copies its mirror through the
    /// centre, so a half turn of the surface it covers leaves the texture unchanged.
    pub fn point_symmetric(&mut self, r: UvRect) {
        let (x0, y0, x1, y1) = self.px(r);
        let count = (x1 - x0) * (y1 - y0);
        for k in count.div_ceil(2)..count {
            let (x, y) = (x0 + k % (x1 - x0), y0 + k / (x1 - x0));
            let p = *self.img.get_pixel(x0 + x1 - 1 - x, y0 + y1 - 1 - y);
            self.img.put_pixel(x, y, p);
        }
    }

    pub fn into_texture(self) -> Texture {
        Texture { image: self.img }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_symmetry_holds_pixel_by_pixel() {
        let mut c = Canvas::new(32, 16, 7);
        let r = UvRect::new(0.25, 0.0, 0.75, 1.0);
        c.speckle(UvRect::FULL, 40, (1.0, 3.0), [200, 10, 10]);
        c.point_symmetric(r);
        let (x0, x1, h) = (8, 24, 16);
        for y in 0..h {
            for x in x0..x1 {
                assert_eq!(
                    c.img.get_pixel(x, y),
                    c.img.get_pixel(x0 + x1 - 1 - x, h - 1 - y)
                );
            }
        }
    }

    #[test]
    fn same_seed_same_pixels_other_seed_other_pixels() {
        let paint = |seed| {
            let mut c = Canvas::new(64, 64, seed);
            c.text(UvRect::FULL, 6, [255, 255, 255]);
            c.grain(UvRect::FULL, 0.1);
            c.into_texture().image.into_raw()
        };
        assert_eq!(paint(1), paint(1));
        assert_ne!(paint(1), paint(2));
    }
}
