//! Same-size 3x3 convolutions (stride 1, padding = dilation, one group) on f32 slices, as one
//! im2col matrix and one matrix product per sample: the kernels of training's convolution on
//! flex ([`super::conv_grad`]).
//!
//! The im2col rows are ordered `(c_in, i, j)`, PyTorch's order of a `[C_out, C_in, 3, 3]`
//! weight, so the weight is the product's left operand `[C_out, 9 C_in]` as it is stored, with
//! no copy. Unlike the tap products of [`super::taps`], the product covers only the real
//! output pixels (no `2d` padding columns, which cost 40 % on the dilated encoder's 15x20
//! maps) and runs as one matrix product with a long inner dimension, where the gemm crate is
//! fastest. With `P = H W` pixels and `K = 9 C_in`:
//!
//! - forward: `Y = W . cols(X)`, `[C_out, K] x [K, P]`;
//! - weight gradient: `dW = sum_b dY . cols(X)^T`, `[C_out, P] x [P, K]` per sample;
//! - input gradient: `dX = col2im(W^T . dY)`, `[K, C_out] x [C_out, P]`, then each column
//!   added back at the pixel it was read from.
//!
//! im2col and col2im run in parallel over input channels; the products use every thread.

use burn::prelude::*;
use rayon::prelude::*;

/// The shape of one convolution: `x` `[B, C_in, H, W]`, weight `[C_out, C_in, 3, 3]`, output
/// `[B, C_out, H, W]`, dilation (and padding) `d`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conv3x3 {
    pub batch: usize,
    pub c_in: usize,
    pub c_out: usize,
    pub h: usize,
    pub w: usize,
    pub d: usize,
}

impl Conv3x3 {
    fn pixels(&self) -> usize {
        self.h * self.w
    }

    /// The im2col matrix's rows, `9 C_in`.
    fn rows(&self) -> usize {
        9 * self.c_in
    }

    /// For kernel tap `k = 3 i + j`, the offsets `((i - 1) d, (j - 1) d)` it reads at.
    fn offsets(&self, k: usize) -> (isize, isize) {
        let d = self.d as isize;
        ((k / 3) as isize * d - d, (k % 3) as isize * d - d)
    }

    /// For column offset `dx`, the output columns `x0..x1` whose input `x + dx` is inside the
    /// map (empty when the dilation is wider than the map).
    fn valid_columns(&self, dx: isize) -> (usize, usize) {
        let w = self.w as isize;
        let x0 = (-dx).clamp(0, w);
        let x1 = (w - dx).clamp(x0, w);
        (x0 as usize, x1 as usize)
    }

    /// The stretches of tap `k`'s im2col row (`H W` long) that read from inside the map, one
    /// per output row at most; the rest of the row is padding.
    fn runs(&self, k: usize) -> impl Iterator<Item = Run> + '_ {
        let (dy, dx) = self.offsets(k);
        let (x0, x1) = self.valid_columns(dx);
        (0..self.h).filter_map(move |y| {
            let sy = y as isize + dy;
            (sy >= 0 && sy < self.h as isize && x0 < x1).then(|| Run {
                out: y * self.w + x0,
                src: sy as usize * self.w + (x0 as isize + dx) as usize,
                len: x1 - x0,
            })
        })
    }
}

/// Row entries `out..out + len` of an im2col row hold input pixels `src..src + len` of their
/// channel's `[H W]` plane.
struct Run {
    out: usize,
    src: usize,
    len: usize,
}

/// `cols` `[9 C_in, H W]` of one sample `x` `[C_in, H, W]`: row `9 c + k` holds channel `c`
/// read at tap `k`'s offset, zero outside the map.
fn im2col(s: &Conv3x3, x: &[f32], cols: &mut [f32]) {
    let p = s.pixels();
    cols.par_chunks_mut(9 * p)
        .zip(x.par_chunks(p))
        .for_each(|(rows, plane)| {
            for (k, row) in rows.chunks_mut(p).enumerate() {
                row.fill(0.0);
                for r in s.runs(k) {
                    row[r.out..r.out + r.len].copy_from_slice(&plane[r.src..r.src + r.len]);
                }
            }
        });
}

/// The adjoint of [`im2col`]: `dx` `[C_in, H, W]` = every entry of `cols` added back at the
/// pixel it was read from.
fn col2im(s: &Conv3x3, cols: &[f32], dx: &mut [f32]) {
    let p = s.pixels();
    dx.par_chunks_mut(p)
        .zip(cols.par_chunks(9 * p))
        .for_each(|(plane, rows)| {
            plane.fill(0.0);
            for (k, row) in rows.chunks(p).enumerate() {
                for r in s.runs(k) {
                    let src = &row[r.out..r.out + r.len];
                    for (o, v) in plane[r.src..r.src + r.len].iter_mut().zip(src) {
                        *o += v;
                    }
                }
            }
        });
}

fn check(s: &Conv3x3, name: &str, data: &[f32], len: usize) {
    assert_eq!(
        data.len(),
        len,
        "conv3x3 {s:?}: {name} has the wrong length"
    );
}

fn check_output_grad(s: &Conv3x3, grad: &Tensor<4>) {
    let want = [s.batch, s.c_out, s.h, s.w];
    assert_eq!(grad.dims(), want, "conv3x3 {s:?}: output gradient shape");
}

fn matrix(values: Vec<f32>, shape: [usize; 2], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, shape), device)
}

fn into_values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32 values")
}

/// Per-sample `[C, H W]` results stacked to `[B, C, H, W]`.
fn stack(parts: Vec<Tensor<2>>, c: usize, s: &Conv3x3) -> Tensor<4> {
    let parts: Vec<Tensor<3>> = parts.into_iter().map(|t| t.unsqueeze_dim(0)).collect();
    Tensor::cat(parts, 0).reshape([s.batch, c, s.h, s.w])
}

/// The convolution of `x` `[B, C_in, H, W]` with `weight` `[C_out, C_in, 3, 3]` viewed as
/// `[C_out, 9 C_in]`, no bias: `[B, C_out, H, W]`, on `weight`'s device.
pub fn forward(s: &Conv3x3, x: &[f32], weight: Tensor<2>) -> Tensor<4> {
    let (p, k) = (s.pixels(), s.rows());
    check(s, "input", x, s.batch * s.c_in * p);
    assert_eq!(weight.dims(), [s.c_out, k], "conv3x3 {s:?}: weight shape");
    let device = weight.device();
    let parts = x
        .chunks(s.c_in * p)
        .map(|x| {
            let mut cols = vec![0.0; k * p];
            im2col(s, x, &mut cols);
            weight.clone().matmul(matrix(cols, [k, p], &device))
        })
        .collect();
    stack(parts, s.c_out, s)
}

/// The gradient of the input, `[B, C_in, H, W]`, from the output's `grad` `[B, C_out, H, W]`.
pub fn input_grad(s: &Conv3x3, grad: Tensor<4>, weight: Tensor<2>) -> Tensor<4> {
    let (p, k) = (s.pixels(), s.rows());
    check_output_grad(s, &grad);
    assert_eq!(weight.dims(), [s.c_out, k], "conv3x3 {s:?}: weight shape");
    let device = weight.device();
    let transposed = weight.transpose();
    let grad = grad.reshape([s.batch, s.c_out, p]);
    let mut dx = vec![0.0; s.batch * s.c_in * p];
    for (b, dx) in dx.chunks_mut(s.c_in * p).enumerate() {
        let grad = grad.clone().narrow(0, b, 1).reshape([s.c_out, p]);
        let cols = into_values(transposed.clone().matmul(grad));
        col2im(s, &cols, dx);
    }
    Tensor::from_data(TensorData::new(dx, [s.batch, s.c_in, s.h, s.w]), &device)
}

/// The gradient of the weight, `[C_out, 9 C_in]`, summed over the batch.
pub fn weight_grad(s: &Conv3x3, x: &[f32], grad: Tensor<4>) -> Tensor<2> {
    let (p, k) = (s.pixels(), s.rows());
    check(s, "input", x, s.batch * s.c_in * p);
    check_output_grad(s, &grad);
    let device = grad.device();
    let grad = grad.reshape([s.batch, s.c_out, p]);
    let parts = x.chunks(s.c_in * p).enumerate().map(|(b, x)| {
        let mut cols = vec![0.0; k * p];
        im2col(s, x, &mut cols);
        let grad = grad.clone().narrow(0, b, 1).reshape([s.c_out, p]);
        grad.matmul(matrix(cols, [k, p], &device).transpose())
    });
    parts.reduce(|a, b| a + b).expect("a batch of at least one")
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The convolution by its definition, in f64.
    fn direct(s: &Conv3x3, x: &[f32], weight: &[f32]) -> Vec<f64> {
        let (h, w, d) = (s.h as isize, s.w as isize, s.d as isize);
        let mut out = vec![0.0; s.batch * s.c_out * s.pixels()];
        for b in 0..s.batch {
            for o in 0..s.c_out {
                for y in 0..h {
                    for xx in 0..w {
                        let mut acc = 0.0f64;
                        for c in 0..s.c_in {
                            for i in 0..3isize {
                                for j in 0..3isize {
                                    let (sy, sx) = (y + (i - 1) * d, xx + (j - 1) * d);
                                    if sy < 0 || sy >= h || sx < 0 || sx >= w {
                                        continue;
                                    }
                                    let xi = ((b * s.c_in + c) as isize * h + sy) * w + sx;
                                    let wi = ((o * s.c_in + c) * 3 + i as usize) * 3 + j as usize;
                                    acc += x[xi as usize] as f64 * weight[wi] as f64;
                                }
                            }
                        }
                        out[((b * s.c_out + o) as isize * h + y) as usize * s.w + xx as usize] =
                            acc;
                    }
                }
            }
        }
        out
    }

    fn random(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
        (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect()
    }

    fn dot(a: &[f32], b: &[f32]) -> f64 {
        a.iter().zip(b).map(|(a, b)| *a as f64 * *b as f64).sum()
    }

    const SHAPES: [Conv3x3; 4] = [
        Conv3x3 {
            batch: 1,
            c_in: 3,
            c_out: 4,
            h: 5,
            w: 7,
            d: 1,
        },
        Conv3x3 {
            batch: 2,
            c_in: 5,
            c_out: 3,
            h: 6,
            w: 4,
            d: 2,
        },
        // The dilation wider than the map: the outer taps read only padding.
        Conv3x3 {
            batch: 1,
            c_in: 4,
            c_out: 2,
            h: 3,
            w: 9,
            d: 4,
        },
        Conv3x3 {
            batch: 2,
            c_in: 16,
            c_out: 8,
            h: 8,
            w: 8,
            d: 1,
        },
    ];

    fn weight_matrix(s: &Conv3x3, weight: &[f32]) -> Tensor<2> {
        matrix(weight.to_vec(), [s.c_out, s.rows()], &Device::flex())
    }

    #[test]
    fn forward_matches_the_definition() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for s in SHAPES {
            let x = random(&mut rng, s.batch * s.c_in * s.pixels());
            let weight = random(&mut rng, s.c_out * s.rows());
            let got = into_values(forward(&s, &x, weight_matrix(&s, &weight)));
            let want = direct(&s, &x, &weight);
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert!((*g as f64 - w).abs() < 1e-5, "{s:?}: {g} against {w}");
            }
        }
    }

    /// Both gradients are the adjoints of the forward: `<dY, conv(X, W)>` equals
    /// `<input_grad(dY), X>` and `<weight_grad(X, dY), W>`, for random X, W and dY.
    #[test]
    fn gradients_are_the_forwards_adjoints() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for s in SHAPES {
            let x = random(&mut rng, s.batch * s.c_in * s.pixels());
            let weight = random(&mut rng, s.c_out * s.rows());
            let dy = random(&mut rng, s.batch * s.c_out * s.pixels());
            let y = into_values(forward(&s, &x, weight_matrix(&s, &weight)));
            let reference = dot(&dy, &y);
            let dy_t = Tensor::<4>::from_data(
                TensorData::new(dy.clone(), [s.batch, s.c_out, s.h, s.w]),
                &Device::flex(),
            );
            let dx = into_values(input_grad(&s, dy_t.clone(), weight_matrix(&s, &weight)));
            let dw = into_values(weight_grad(&s, &x, dy_t));
            let (through_x, through_w) = (dot(&dx, &x), dot(&dw, &weight));
            let tol = 1e-4 * (1.0 + reference.abs());
            assert!(
                (through_x - reference).abs() < tol,
                "{s:?}: dX {through_x} against {reference}"
            );
            assert!(
                (through_w - reference).abs() < tol,
                "{s:?}: dW {through_w} against {reference}"
            );
        }
    }
}
