//! Object symmetries: BOP's discrete and continuous symmetries turned into the finite set of
//! model-frame transforms that evaluation (MSSD, MSPD, ADD-S) minimises over, and the lists of
//! objects DenseFusion and BOP treat as symmetric.
//!
//! BOP writes a discrete symmetry as a row-major 4x4 matrix with the translation in
//! millimetres, and a continuous one as a rotation axis plus a point on it (`offset`, mm).

use std::f64::consts::PI;

use glam::{DMat3, DVec3};

use crate::geometry::Pose;
use crate::model::{ContinuousSymmetry, ModelInfo};

/// DenseFusion's symmetric LineMod objects (BOP ids): eggbox, glue.
pub const DENSEFUSION_LM_SYMMETRIC: [u32; 2] = [10, 11];
/// DenseFusion's symmetric YCB-Video objects (1-based class ids = BOP ids): 024_bowl,
/// 036_wood_block, 051_large_clamp, 052_extra_large_clamp, 061_foam_brick. DenseFusion's
/// code holds them 0-based (12, 15, 18, 19, 20).
pub const DENSEFUSION_YCBV_SYMMETRIC: [u32; 5] = [13, 16, 19, 20, 21];
/// Objects with symmetries in BOP's `ycbv` models_info.json.
pub const BOP_YCBV_SYMMETRIC: [u32; 8] = [1, 13, 14, 16, 18, 19, 20, 21];
/// Objects with symmetries in BOP's `lm` models_info.json: bowl, cup, eggbox, glue.
pub const BOP_LM_SYMMETRIC: [u32; 4] = [3, 7, 10, 11];

/// bop_toolkit's default `max_sym_disc_step` (a fraction of the diameter, see
/// [`symmetry_transformations`]).
pub const BOP_MAX_SYM_DISC_STEP: f64 = 0.01;

/// The most steps a continuous symmetry is cut into; guards against a step of ~0.
const MAX_CONTINUOUS_STEPS: usize = 1 << 16;

/// A BOP row-major 4x4 matrix (translation in mm) as a pose. The last row is not read.
pub fn pose_from_bop_4x4(m: &[f64; 16]) -> Pose {
    Pose::from_row_major(
        [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]],
        [m[3], m[7], m[11]],
    )
}

/// A pose as BOP's row-major 4x4 matrix (translation in mm, last row `0 0 0 1`).
pub fn pose_to_bop_4x4(p: &Pose) -> [f64; 16] {
    let r = p.r_row_major();
    let t = p.t_mm;
    [
        r[0], r[1], r[2], t.x, r[3], r[4], r[5], t.y, r[6], r[7], r[8], t.z, 0.0, 0.0, 0.0, 1.0,
    ]
}

/// Number of rotations a continuous symmetry is cut into, as bop_toolkit computes it:
/// `ceil(pi / max_sym_disc_step)`. Clamped to `1..=65536` so that a zero, negative or
/// non-finite step cannot loop forever or allocate without bound.
pub fn continuous_step_count(max_sym_disc_step: f64) -> usize {
    let n = (PI / max_sym_disc_step).ceil();
    if n.is_finite() && n >= 1.0 {
        (n as usize).min(MAX_CONTINUOUS_STEPS)
    } else if n.is_infinite() && n > 0.0 {
        MAX_CONTINUOUS_STEPS
    } else {
        1
    }
}

/// The rotations `i * 2pi / count` about `sym`'s axis through its offset, `i = 0..count`.
/// `None` when the axis has no direction.
fn discretise(sym: &ContinuousSymmetry, count: usize) -> Option<Vec<Pose>> {
    let axis = DVec3::from_array(sym.axis).try_normalize()?;
    let offset = DVec3::from_array(sym.offset_mm);
    let step = 2.0 * PI / count as f64;
    Some(
        (0..count)
            .map(|i| {
                let r = DMat3::from_axis_angle(axis, i as f64 * step);
                // Rotation about a line through `offset`: p' = R (p - o) + o.
                Pose::new(r, offset - r * offset)
            })
            .collect(),
    )
}

/// The symmetry transformations of a model, as bop_toolkit's
/// `misc.get_symmetry_transformations`: the identity, then each discrete symmetry; when
/// continuous symmetries exist, every discrete one (identity included) is composed with each
/// discretised continuous rotation (`R = Rc Rd`, `t = Rc td + tc`), continuous innermost.
///
/// `max_sym_disc_step` is bop_toolkit's parameter: the largest fraction of the diameter that
/// the vertex farthest from the axis may travel between consecutive rotations; each
/// continuous symmetry gets `ceil(pi / max_sym_disc_step)` rotations (its first is the
/// identity). BOP uses 0.01 ([`BOP_MAX_SYM_DISC_STEP`]): 315 rotations. A continuous
/// symmetry with a zero axis is skipped with a warning. Translations in millimetres.
pub fn symmetry_transformations(info: &ModelInfo, max_sym_disc_step: f64) -> Vec<Pose> {
    let mut discrete = vec![Pose::IDENTITY];
    discrete.extend(info.symmetries_discrete.iter().copied());

    let count = continuous_step_count(max_sym_disc_step);
    let mut continuous = Vec::new();
    for sym in &info.symmetries_continuous {
        match discretise(sym, count) {
            Some(rotations) => continuous.extend(rotations),
            None => tracing::warn!(
                "continuous symmetry with axis {:?} has no direction; skipped",
                sym.axis
            ),
        }
    }
    if continuous.is_empty() {
        return discrete;
    }
    discrete
        .iter()
        .flat_map(|d| continuous.iter().map(move |c| c.compose(d)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn z_symmetric(offset: [f64; 3]) -> ModelInfo {
        ModelInfo {
            symmetries_continuous: vec![ContinuousSymmetry {
                axis: [0.0, 0.0, 2.0],
                offset_mm: offset,
            }],
            ..Default::default()
        }
    }

    #[test]
    fn step_count_follows_bop() {
        assert_eq!(continuous_step_count(0.01), 315);
        assert_eq!(continuous_step_count(PI / 4.0), 4);
        assert_eq!(continuous_step_count(1.0), 4);
        assert_eq!(continuous_step_count(10.0), 1);
        assert_eq!(continuous_step_count(0.0), MAX_CONTINUOUS_STEPS);
        assert_eq!(continuous_step_count(-1.0), 1);
        assert_eq!(continuous_step_count(f64::NAN), 1);
    }

    #[test]
    fn continuous_z_axis_gives_quarter_turns() {
        // pi / (pi/4) = 4 steps of 90 degrees.
        let t = symmetry_transformations(&z_symmetric([0.0; 3]), PI / 4.0);
        assert_eq!(t.len(), 4);
        let x = DVec3::X;
        let expected = [DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y];
        for (pose, e) in t.iter().zip(expected) {
            assert!((pose.transform_point(x) - e).length() < 1e-12, "{pose:?}");
            assert!((pose.transform_point(DVec3::Z) - DVec3::Z).length() < 1e-12);
            assert!(pose.orthonormality_error() < 1e-12);
        }
    }

    #[test]
    fn offset_axis_keeps_its_points_fixed() {
        let o = [10.0, -5.0, 3.0];
        let t = symmetry_transformations(&z_symmetric(o), 1.0);
        let on_axis = DVec3::new(10.0, -5.0, 42.0);
        for pose in &t {
            assert!((pose.transform_point(on_axis) - on_axis).length() < 1e-9);
        }
        // Half a turn about the offset axis maps (11, -5, 0) to (9, -5, 0).
        let half = &t[2];
        let p = half.transform_point(DVec3::new(11.0, -5.0, 0.0));
        assert!((p - DVec3::new(9.0, -5.0, 0.0)).length() < 1e-9, "{p}");
    }

    #[test]
    fn discrete_symmetries_compose_with_continuous_ones() {
        // A flip about x (z -> -z) with a shift of 4 mm along z, plus a continuous z symmetry.
        let flip = Pose::new(
            DMat3::from_diagonal(DVec3::new(1.0, -1.0, -1.0)),
            DVec3::Z * 4.0,
        );
        let mut info = z_symmetric([0.0; 3]);
        info.symmetries_discrete.push(flip);
        let t = symmetry_transformations(&info, PI / 2.0); // 2 steps: 0 and pi
        assert_eq!(t.len(), 4);
        assert_eq!(t[0], Pose::IDENTITY);
        // Order: (identity, c0), (identity, c1), (flip, c0), (flip, c1).
        let p = DVec3::new(1.0, 2.0, 3.0);
        let rz_pi = |q: DVec3| DVec3::new(-q.x, -q.y, q.z);
        let expect = [
            p,
            rz_pi(p),
            flip.transform_point(p),
            rz_pi(flip.transform_point(p)),
        ];
        for (pose, e) in t.iter().zip(expect) {
            assert!(
                (pose.transform_point(p) - e).length() < 1e-12,
                "{pose:?} vs {e}"
            );
        }
        // Without continuous symmetries the list is identity + discrete.
        info.symmetries_continuous.clear();
        assert_eq!(
            symmetry_transformations(&info, 0.01),
            vec![Pose::IDENTITY, flip]
        );
    }

    #[test]
    fn zero_axis_is_skipped_and_4x4_round_trips() {
        let info = z_symmetric([0.0; 3]);
        let mut bad = info.clone();
        bad.symmetries_continuous[0].axis = [0.0; 3];
        assert_eq!(symmetry_transformations(&bad, 0.5), vec![Pose::IDENTITY]);

        let m = [
            -0.999964,
            -0.00333777,
            -0.0077452,
            0.232611,
            0.00321462,
            -0.999869,
            0.0158593,
            0.694388,
            -0.00779712,
            0.0158338,
            0.999844,
            -0.0792063,
            0.0,
            0.0,
            0.0,
            1.0,
        ];
        let p = pose_from_bop_4x4(&m);
        assert_eq!(p.t_mm, DVec3::new(0.232611, 0.694388, -0.0792063));
        assert_eq!(p.r.col(0), DVec3::new(-0.999964, 0.00321462, -0.00779712));
        assert_eq!(pose_to_bop_4x4(&p), m);
    }
}
