//! Bilinear resizing as two matrix products, as PyTorch's `F.interpolate(mode="bilinear")`.
//!
//! Bilinear interpolation is separable: `out = A_h x A_w^T` per channel, where each row of
//! `A_h` (`[H_out, H_in]`) and `A_w` holds the two weights of one output coordinate. burn-flex's
//! `interpolate` computes every output element on one thread (about 8 ms for DenseFusion's
//! 1024-channel 15x20 -> 30x40 upsampling on a 2-core VM); the two products take well under a
//! millisecond there, and they are differentiable on every backend.

use burn::prelude::*;

/// PyTorch's source coordinate of output index `i` and its two neighbours' weights along one
/// axis of `n_in` -> `n_out` samples, as a dense `[n_out, n_in]` row-major matrix.
pub fn bilinear_matrix(n_in: usize, n_out: usize, align_corners: bool) -> Vec<f32> {
    let mut a = vec![0.0f32; n_out * n_in];
    for i in 0..n_out {
        // aten/src/ATen/native/UpSample.h: area_pixel_compute_source_index.
        let src = if align_corners {
            if n_out > 1 {
                i as f32 * ((n_in - 1) as f32 / (n_out - 1) as f32)
            } else {
                0.0
            }
        } else {
            let scale = n_in as f32 / n_out as f32;
            (scale * (i as f32 + 0.5) - 0.5).max(0.0)
        };
        let i0 = (src.floor() as usize).min(n_in - 1);
        let i1 = (i0 + 1).min(n_in - 1);
        let lambda = src - i0 as f32;
        a[i * n_in + i0] += 1.0 - lambda;
        a[i * n_in + i1] += lambda;
    }
    a
}

/// `[B, C, H, W] -> [B, C, out_h, out_w]`, bilinear, with PyTorch's `align_corners` meaning.
pub fn resize_bilinear(x: Tensor<4>, out_hw: [usize; 2], align_corners: bool) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let [oh, ow] = out_hw;
    let device = x.device();
    let matrix = |n_in, n_out, rows: usize, cols: usize| {
        Tensor::<2>::from_data(
            TensorData::new(bilinear_matrix(n_in, n_out, align_corners), [rows, cols]),
            &device,
        )
    };
    let a_w_t = matrix(w, ow, ow, w).transpose();
    let a_h = matrix(h, oh, oh, h).reshape([1, oh, h]);
    let along_w = x.reshape([b * c * h, w]).matmul(a_w_t);
    a_h.matmul(along_w.reshape([b * c, h, ow]))
        .reshape([b, c, oh, ow])
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;
    use burn::tensor::module::interpolate;
    use burn::tensor::ops::{InterpolateMode, InterpolateOptions};

    /// Against burn's own bilinear `interpolate` (which the DenseFusion fixture test checks
    /// against PyTorch) for both corner conventions, up and down, odd and even sizes.
    /// The two sum in different orders (a product of matrices against burn's per-pixel
    /// lerp), so they differ by a few f32 ulps of values up to ~4: 2e-6 once failed on CI.
    /// A wrong weight or corner rule errs by 1e-2 or more.
    #[test]
    fn matches_burn_interpolate() {
        let device = Device::default();
        let _rng = crate::device_rng::seeded(&device, 1);
        let x = Tensor::<4>::random([2, 3, 5, 7], Distribution::Normal(0.0, 1.0), &device);
        for align_corners in [true, false] {
            for out in [[10, 14], [15, 20], [1, 1], [2, 3], [6, 6], [3, 4]] {
                let options = InterpolateOptions::new(InterpolateMode::Bilinear)
                    .with_align_corners(align_corners)
                    .with_output_size(out);
                let expected = interpolate(x.clone(), options);
                let got = resize_bilinear(x.clone(), out, align_corners);
                assert_eq!(got.dims(), expected.dims());
                let err: f32 = (got - expected).abs().max().into_scalar();
                assert!(err < 1e-5, "{out:?} align {align_corners}: max error {err}");
            }
        }
    }

    #[test]
    fn rows_sum_to_one() {
        for (n_in, n_out) in [(15, 30), (1, 6), (6, 15), (40, 20)] {
            for align in [true, false] {
                let a = bilinear_matrix(n_in, n_out, align);
                for row in a.chunks(n_in) {
                    assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-6);
                }
            }
        }
    }
}
