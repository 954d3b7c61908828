//! Rigid alignment of two point sets (rotation + translation, mm): the transform that moves a
//! `source` set onto a `target` set, and the RMS of the remaining nearest-point distances.
//!
//! Point-to-point ICP (Besl & McKay 1992) with exact nearest neighbours from a k-d tree
//! (kiddo) and the closed-form Kabsch / Umeyama step (an SVD, nalgebra). ICP only finds the
//! minimum nearest its start, so [`align`] starts it from several guesses and keeps the best:
//! the centroid shift alone (the right start when the two frames differ by a translation,
//! whatever the shape's symmetry), and the principal axes of the two sets matched in all 24
//! proper ways (every axis order and sign with determinant +1), which covers the sign
//! ambiguity of PCA and the axis-order ambiguity of shapes with near-equal extents.
//!
//! A shape with a symmetry (a cylinder, a box) has several transforms with the same residual;
//! geometry alone cannot tell them apart. [`align`] keeps the earliest start among those
//! within [`AlignOptions::tie_mm`] of the best, so a pure shift wins such ties.

use glam::{DMat3, DVec3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, SymmetricEigen};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::Pose;

/// Exact nearest-neighbour queries on a fixed point set (mm).
pub struct NearestPoints {
    points: Vec<DVec3>,
    tree: ImmutableKdTree<f64, 3>,
}

impl std::fmt::Debug for NearestPoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NearestPoints")
            .field("len", &self.points.len())
            .finish_non_exhaustive()
    }
}

impl NearestPoints {
    /// A tree over `points`; an error for an empty set or non-finite coordinates.
    pub fn new(points: Vec<DVec3>) -> Result<NearestPoints> {
        if points.is_empty() || points.iter().any(|p| !p.is_finite()) {
            return Err(Error::Invalid(
                "nearest-point search needs a non-empty set of finite points".into(),
            ));
        }
        let coords: Vec<[f64; 3]> = points.iter().map(|p| p.to_array()).collect();
        let tree = ImmutableKdTree::new_from_slice(&coords)
            .map_err(|e| Error::Invalid(format!("k-d tree: {e:?}")))?;
        Ok(NearestPoints { points, tree })
    }

    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    /// The point nearest `q` and its squared distance (mm²).
    pub fn nearest(&self, q: DVec3) -> (DVec3, f64) {
        let n = self
            .tree
            .query(&q.to_array())
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        (self.points[n.item as usize], n.distance)
    }

    /// RMS over `source` of the distance from `transform · p` to its nearest point, mm.
    pub fn rms(&self, source: &[DVec3], transform: &Pose) -> f64 {
        let sum: f64 = source
            .iter()
            .map(|&p| self.nearest(transform.transform_point(p)).1)
            .sum();
        (sum / source.len().max(1) as f64).sqrt()
    }
}

/// Options for [`icp`] and [`align`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignOptions {
    /// ICP iterations at most, per start.
    pub max_iterations: usize,
    /// ICP stops once an iteration lowers the RMS by less than this, mm.
    pub tolerance_mm: f64,
    /// Try the 24 principal-axis starts as well as the centroid shift.
    pub pca_starts: bool,
    /// A later start must beat the best so far by more than this (mm of RMS) to replace it.
    pub tie_mm: f64,
}

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            max_iterations: 200,
            tolerance_mm: 1e-6,
            pca_starts: true,
            tie_mm: 1e-3,
        }
    }
}

/// The result of an alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// Moves the source onto the target: `target ≈ transform · source` (mm).
    pub transform: Pose,
    /// RMS of the source points' distances to their nearest target points, mm.
    pub rms_mm: f64,
    /// ICP iterations of the winning start.
    pub iterations: usize,
    /// Which start won: 0 is the centroid shift, 1..=24 the principal-axis matchings.
    pub start: usize,
}

/// The rigid transform minimising `Σ |R s_i + t - d_i|²` over paired points (Kabsch /
/// Umeyama without scale), or `None` for fewer than three pairs or different lengths.
/// Degenerate (collinear) pairs give one of the minimisers.
pub fn kabsch(source: &[DVec3], target: &[DVec3]) -> Option<Pose> {
    if source.len() != target.len() || source.len() < 3 {
        return None;
    }
    let n = source.len() as f64;
    let cs = source.iter().sum::<DVec3>() / n;
    let ct = target.iter().sum::<DVec3>() / n;
    // H = Σ (s - cs)(t - ct)ᵀ
    let mut h = Matrix3::<f64>::zeros();
    for (s, t) in source.iter().zip(target) {
        let (a, b) = (*s - cs, *t - ct);
        h += nalgebra::Vector3::new(a.x, a.y, a.z) * nalgebra::RowVector3::new(b.x, b.y, b.z);
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let v = v_t.transpose();
    // The sign correction keeps R a rotation (det +1) rather than a reflection.
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, d)) * u.transpose();
    let r = to_glam(&r);
    Some(Pose::new(r, ct - r * cs))
}

/// Point-to-point ICP from `init`: each iteration pairs every source point with its nearest
/// target point and solves for the best rigid transform of those pairs.
pub fn icp(
    source: &[DVec3],
    target: &NearestPoints,
    init: Pose,
    options: &AlignOptions,
) -> Alignment {
    let mut transform = init;
    let mut matched = vec![DVec3::ZERO; source.len()];
    let mut rms = f64::INFINITY;
    let mut iterations = 0;
    for _ in 0..options.max_iterations {
        let mut sum = 0.0;
        for (m, &p) in matched.iter_mut().zip(source) {
            let (q, d2) = target.nearest(transform.transform_point(p));
            *m = q;
            sum += d2;
        }
        let current = (sum / source.len().max(1) as f64).sqrt();
        let improved = rms - current;
        rms = current;
        if improved < options.tolerance_mm {
            break;
        }
        let Some(next) = kabsch(source, &matched) else {
            break;
        };
        transform = next;
        iterations += 1;
    }
    Alignment {
        transform,
        rms_mm: target.rms(source, &transform),
        iterations,
        start: 0,
    }
}

/// The starts [`align`] tries: the centroid shift first, then (with `pca_starts`) the 24
/// principal-axis matchings.
pub fn initial_guesses(source: &[DVec3], target: &[DVec3], pca_starts: bool) -> Vec<Pose> {
    let (cs, ct) = (centroid(source), centroid(target));
    let mut out = vec![Pose::new(DMat3::IDENTITY, ct - cs)];
    if pca_starts {
        let (vs, vt) = (principal_axes(source, cs), principal_axes(target, ct));
        for g in cube_rotations() {
            let r = vt * g * vs.transpose();
            out.push(Pose::new(r, ct - r * cs));
        }
    }
    out
}

/// The rigid transform moving `source` onto `target` (mm), from the best of the
/// [`initial_guesses`]; see the module documentation.
pub fn align(source: &[DVec3], target: &[DVec3], options: &AlignOptions) -> Result<Alignment> {
    let tree = NearestPoints::new(target.to_vec())?;
    align_to(source, &tree, options)
}

/// [`align`] onto a prebuilt target tree.
///
/// Every start first runs a coarse ICP on at most [`COARSE_POINTS`] of the source points;
/// the centroid-shift start and the few starts whose coarse residual beats it are then
/// refined on all points, and the tie rule of the module documentation picks among those.
pub fn align_to(
    source: &[DVec3],
    target: &NearestPoints,
    options: &AlignOptions,
) -> Result<Alignment> {
    if source.len() < 3 || source.iter().any(|p| !p.is_finite()) {
        return Err(Error::Invalid(
            "alignment needs at least three finite source points".into(),
        ));
    }
    let starts = initial_guesses(source, target.points(), options.pca_starts);
    let step = source.len().div_ceil(COARSE_POINTS);
    let coarse_source: Vec<DVec3> = source.iter().step_by(step).copied().collect();
    let coarse_options = AlignOptions {
        max_iterations: options.max_iterations.min(COARSE_ITERATIONS),
        tolerance_mm: options.tolerance_mm.max(COARSE_TOLERANCE_MM),
        ..*options
    };
    // Parallel over starts; every choice below runs in start order, so it is deterministic.
    let coarse: Vec<f64> = starts
        .par_iter()
        .map(|s| icp(&coarse_source, target, *s, &coarse_options).rms_mm)
        .collect();
    let mut challengers: Vec<usize> = (1..starts.len())
        .filter(|&i| coarse[i] < coarse[0] - options.tie_mm)
        .collect();
    challengers.sort_by(|&a, &b| coarse[a].total_cmp(&coarse[b]).then(a.cmp(&b)));
    challengers.truncate(REFINED_CHALLENGERS);
    challengers.sort_unstable();
    let refine: Vec<usize> = std::iter::once(0).chain(challengers).collect();
    let refined: Vec<Alignment> = refine
        .par_iter()
        .map(|&i| Alignment {
            start: i,
            ..icp(source, target, starts[i], options)
        })
        .collect();
    let mut best = refined[0];
    for r in &refined[1..] {
        if r.rms_mm < best.rms_mm - options.tie_mm {
            best = *r;
        }
    }
    Ok(best)
}

/// Source points of the coarse stage, at most.
pub const COARSE_POINTS: usize = 400;
const COARSE_ITERATIONS: usize = 40;
const COARSE_TOLERANCE_MM: f64 = 1e-3;
/// Starts besides the centroid shift that are refined on all points.
const REFINED_CHALLENGERS: usize = 3;

fn centroid(points: &[DVec3]) -> DVec3 {
    points.iter().sum::<DVec3>() / points.len().max(1) as f64
}

/// Principal axes as the columns of a rotation matrix, largest variance first.
fn principal_axes(points: &[DVec3], c: DVec3) -> DMat3 {
    let mut cov = Matrix3::<f64>::zeros();
    for p in points {
        let d = *p - c;
        let d = nalgebra::Vector3::new(d.x, d.y, d.z);
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let col = |i: usize| {
        let v = eig.eigenvectors.column(order[i]);
        DVec3::new(v[0], v[1], v[2])
    };
    let (a, b) = (col(0), col(1));
    // The third axis from the first two keeps the frame right-handed.
    DMat3::from_cols(a, b, a.cross(b))
}

/// The 24 rotations mapping the coordinate axes onto themselves (signed permutation matrices
/// with determinant +1).
fn cube_rotations() -> Vec<DMat3> {
    const PERMS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut out = Vec::with_capacity(24);
    for perm in PERMS {
        for signs in 0..8u32 {
            let mut cols = [DVec3::ZERO; 3];
            for (j, col) in cols.iter_mut().enumerate() {
                let s = if signs & (1 << j) != 0 { -1.0 } else { 1.0 };
                col[perm[j]] = s;
            }
            let m = DMat3::from_cols(cols[0], cols[1], cols[2]);
            if m.determinant() > 0.0 {
                out.push(m);
            }
        }
    }
    out
}

fn to_glam(m: &Matrix3<f64>) -> DMat3 {
    // Both are column-major.
    let s: [f64; 9] = m.as_slice().try_into().expect("a 3x3 matrix has 9 entries");
    DMat3::from_cols_array(&s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_24_distinct_cube_rotations() {
        let r = cube_rotations();
        assert_eq!(r.len(), 24);
        for (i, a) in r.iter().enumerate() {
            let e = (a.transpose() * *a - DMat3::IDENTITY).to_cols_array();
            assert!(e.iter().all(|v| v.abs() < 1e-15));
            for b in &r[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }

    #[test]
    fn kabsch_solves_a_hand_made_quarter_turn() {
        // 90 degrees about z (x -> y) and a shift of (1, 2, 3).
        let src = [DVec3::X, DVec3::Y, DVec3::Z, DVec3::ZERO];
        let dst = [
            DVec3::new(1.0, 3.0, 3.0),
            DVec3::new(0.0, 2.0, 3.0),
            DVec3::new(1.0, 2.0, 4.0),
            DVec3::new(1.0, 2.0, 3.0),
        ];
        let p = kabsch(&src, &dst).unwrap();
        assert!((p.r * DVec3::X - DVec3::Y).length() < 1e-12, "{:?}", p.r);
        assert!((p.t_mm - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-12);
        assert!(kabsch(&src[..2], &dst[..2]).is_none());
    }
}
