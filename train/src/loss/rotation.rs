//! Quaternions to rotation matrices on the device, differentiable, for the losses.
//!
//! The convention is DenseFusion's (`lib/loss.py`): scalar first `(w, x, y, z)`, normalised before
//! use, and
//! `R = [[1-2(y²+z²), 2(xy-wz), 2(xz+wy)], [2(xy+wz), 1-2(x²+z²), 2(yz-wx)], [2(xz-wy), 2(yz+wx), 1-2(x²+y²)]]`,
//! the matrix `scenes::Quaternion::to_matrix` (and so `pam_infer::poses::MetricPose::rotation`)
//! builds on the host. A model point maps to the camera frame as `R m + t`.

use burn::prelude::*;

/// `[K, 4]` unnormalised quaternions `(w, x, y, z)` -> `[K, 3, 3]` rotations of the normalised
/// quaternions, row-major (`out[k, a, b]` is row `a`, column `b`). The gradient flows through
/// the normalisation, so it is orthogonal to `q` as in DenseFusion's `loss.py`. A zero
/// quaternion has no rotation and gives NaN, as it does there.
pub fn quaternion_to_matrix(q: Tensor<2>) -> Tensor<3> {
    let [k, four] = q.dims();
    assert_eq!(
        four, 4,
        "quaternion_to_matrix: expected [K, 4] (w, x, y, z), got [{k}, {four}]"
    );
    let norm = q.clone().square().sum_dim(1).sqrt();
    let q = q / norm;
    let mut parts = q.chunk(4, 1).into_iter();
    let mut next = || parts.next().expect("four quaternion components");
    let (w, x, y, z) = (next(), next(), next(), next());
    let (xx, yy, zz) = (x.clone().square(), y.clone().square(), z.clone().square());
    let (xy, xz, yz) = (
        x.clone() * y.clone(),
        x.clone() * z.clone(),
        y.clone() * z.clone(),
    );
    let (wx, wy, wz) = (w.clone() * x, w.clone() * y, w * z);
    let entries = vec![
        (yy.clone() + zz.clone()) * -2.0 + 1.0,
        (xy.clone() - wz.clone()) * 2.0,
        (xz.clone() + wy.clone()) * 2.0,
        (xy + wz) * 2.0,
        (xx.clone() + zz) * -2.0 + 1.0,
        (yz.clone() - wx.clone()) * 2.0,
        (xz - wy) * 2.0,
        (yz + wx) * 2.0,
        (xx + yy) * -2.0 + 1.0,
    ];
    Tensor::cat(entries, 1).reshape([k, 3, 3])
}
