//! An independent host computation of DenseFusion's losses in f64, written from the formulas of
//! `lib/loss.py` and `lib/loss_refiner.py` without calling the code under test: the rotation
//! from the axis form `R = (w² - v·v) I + 2 v vᵀ + 2 w [v]×` (not the entry-by-entry formula
//! the crate uses), per-point loops, brute-force nearest neighbours.

pub type V3 = [f64; 3];
pub type M3 = [[f64; 3]; 3];

/// The rotation of the normalised quaternion (w, x, y, z), row-major.
pub fn rotation(q: [f64; 4]) -> M3 {
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|c| c / norm);
    let v = [x, y, z];
    let vv = x * x + y * y + z * z;
    let cross = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]];
    let mut r = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let identity = if a == b { w * w - vv } else { 0.0 };
            r[a][b] = identity + 2.0 * v[a] * v[b] + 2.0 * w * cross[a][b];
        }
    }
    r
}

pub fn apply(r: &M3, p: V3) -> V3 {
    [0, 1, 2].map(|a| r[a][0] * p[0] + r[a][1] * p[1] + r[a][2] * p[2])
}

/// `Rᵀ p`.
pub fn apply_transpose(r: &M3, p: V3) -> V3 {
    [0, 1, 2].map(|a| r[0][a] * p[0] + r[1][a] * p[1] + r[2][a] * p[2])
}

pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn dist(a: V3, b: V3) -> f64 {
    let d = sub(a, b);
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// Distances from `p` to every target, sorted ascending.
pub fn sorted_distances(p: V3, targets: &[V3]) -> Vec<f64> {
    let mut d: Vec<f64> = targets.iter().map(|&y| dist(p, y)).collect();
    d.sort_by(f64::total_cmp);
    d
}

/// D for one pose: mean over model points of the distance to the paired target (ADD) or to
/// the nearest target (ADD-S).
pub fn pose_distance(r: &M3, t: V3, model: &[V3], target: &[V3], symmetric: bool) -> f64 {
    let total: f64 = model
        .iter()
        .zip(target)
        .map(|(&m, &y)| {
            let x = add(apply(r, m), t);
            if symmetric {
                sorted_distances(x, target)[0]
            } else {
                dist(x, y)
            }
        })
        .sum();
    total / model.len() as f64
}

/// The cloud in the frame of (r, t): `Rᵀ (p - t)`.
pub fn to_frame(r: &M3, t: V3, cloud: &[V3]) -> Vec<V3> {
    cloud
        .iter()
        .map(|&p| apply_transpose(r, sub(p, t)))
        .collect()
}

pub struct EstimatorExpected {
    pub loss: f64,
    pub distances: Vec<f64>,
    pub best: usize,
    pub new_points: Vec<V3>,
    pub new_target: Vec<V3>,
}

/// One estimator sample in f64: the network's outputs and the data.
pub struct EstimatorInput {
    pub rotations: Vec<[f64; 4]>,
    pub translations: Vec<V3>,
    pub confidences: Vec<f64>,
    pub points: Vec<V3>,
    pub model: Vec<V3>,
    pub target: Vec<V3>,
}

/// DenseFusion's estimator loss (`lib/loss.py`) on the host.
pub fn estimator(input: &EstimatorInput, w: f64, symmetric: bool) -> EstimatorExpected {
    let EstimatorInput {
        rotations,
        translations,
        confidences,
        points,
        model,
        target,
    } = input;
    let n = points.len();
    let poses: Vec<(M3, V3)> = (0..n)
        .map(|i| (rotation(rotations[i]), add(points[i], translations[i])))
        .collect();
    let distances: Vec<f64> = poses
        .iter()
        .map(|(r, t)| pose_distance(r, *t, model, target, symmetric))
        .collect();
    let loss = (0..n)
        .map(|i| distances[i] * confidences[i] - w * confidences[i].ln())
        .sum::<f64>()
        / n as f64;
    let mut best = 0;
    for i in 1..n {
        if confidences[i] > confidences[best] {
            best = i;
        }
    }
    let (r, t) = poses[best];
    EstimatorExpected {
        loss,
        best,
        new_points: to_frame(&r, t, points),
        new_target: to_frame(&r, t, target),
        distances,
    }
}

pub struct RefinerExpected {
    pub loss: f64,
    pub new_points: Vec<V3>,
    pub new_target: Vec<V3>,
}

/// DenseFusion's refiner loss (`lib/loss_refiner.py`) on the host.
pub fn refiner(
    q: [f64; 4],
    t: V3,
    model: &[V3],
    target: &[V3],
    points: &[V3],
    symmetric: bool,
) -> RefinerExpected {
    let r = rotation(q);
    RefinerExpected {
        loss: pose_distance(&r, t, model, target, symmetric),
        new_points: to_frame(&r, t, points),
        new_target: to_frame(&r, t, target),
    }
}
