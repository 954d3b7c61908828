//! `quaternion_to_matrix` against a hand-computed rotation, infer's host rotation
//! (`MetricPose::rotation`, verified against PyTorch DenseFusion) and the axis-form reference.

use burn::prelude::*;
use pam_infer::poses::MetricPose;
use pam_train::loss::quaternion_to_matrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::Quaternion;
use scenes::glam::DVec3;

use crate::common::{assert_close, tensor, values};
use crate::reference;

#[test]
fn quarter_turn_about_z_by_hand() {
    // (cos 45°, 0, 0, sin 45°) scaled by 3: the loss must normalise. Rz(90°) sends x to y.
    let s = 3.0 * std::f32::consts::FRAC_1_SQRT_2;
    let r = values(quaternion_to_matrix(tensor(
        &[s, 0.0, 0.0, s],
        [1, 4],
        &Device::flex(),
    )));
    let want = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    assert_close("Rz(90°)", &crate::common::f64s(&r), &want, 1e-6, 0.0);
}

#[test]
fn agrees_with_infer_and_the_axis_form() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let k = 64;
    let q: Vec<f32> = (0..4 * k).map(|_| rng.random_range(-2.0..2.0)).collect();
    let r = values(quaternion_to_matrix(tensor(&q, [k, 4], &Device::flex())));
    for (i, qi) in q.chunks_exact(4).enumerate() {
        let got = &r[9 * i..9 * i + 9];
        let qd = [qi[0] as f64, qi[1] as f64, qi[2] as f64, qi[3] as f64];
        let infer = MetricPose {
            q: Quaternion::new(qd[0], qd[1], qd[2], qd[3]),
            t_m: DVec3::ZERO,
        }
        .rotation();
        let axis = reference::rotation(qd);
        for a in 0..3 {
            for b in 0..3 {
                let g = got[3 * a + b] as f64;
                // glam: col(b)[a] is row a, column b.
                let want_infer = infer.col(b)[a];
                assert!(
                    (g - want_infer).abs() < 2e-6,
                    "q {i} R[{a}][{b}]: {g} vs infer {want_infer}"
                );
                assert!(
                    (g - axis[a][b]).abs() < 2e-6,
                    "q {i} R[{a}][{b}]: {g} vs axis form {}",
                    axis[a][b]
                );
            }
        }
    }
}
