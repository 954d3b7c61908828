//! From network outputs to poses, on the host in f64, exactly as DenseFusion's evaluation
//! scripts do it: the most confident point's hypothesis, then refinement iterations that move
//! the cloud into the current estimate's frame and compose the refiner's correction.

use burn::prelude::*;
use scenes::Quaternion;
use scenes::glam::{DMat3, DMat4, DVec3};

use crate::model::{PoseOutput, PoseRefineNet};

/// A pose in the network's units: a unit quaternion (w >= 0 after refinement) and a
/// translation in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricPose {
    pub q: Quaternion,
    pub t_m: DVec3,
}

impl MetricPose {
    pub fn rotation(&self) -> DMat3 {
        self.q.to_matrix()
    }

    fn to_mat4(self) -> DMat4 {
        let r = self.rotation();
        DMat4::from_cols(
            r.x_axis.extend(0.0),
            r.y_axis.extend(0.0),
            r.z_axis.extend(0.0),
            self.t_m.extend(1.0),
        )
    }

    /// `[qw, qx, qy, qz, tx, ty, tz]`, DenseFusion's pose row.
    pub fn to_row(&self) -> [f64; 7] {
        let [w, x, y, z] = self.q.to_array();
        [w, x, y, z, self.t_m.x, self.t_m.y, self.t_m.z]
    }

    /// The scenes pose (translation in millimetres).
    pub fn to_pose_mm(&self) -> scenes::Pose {
        scenes::Pose::new(self.rotation(), self.t_m * 1000.0)
    }
}

/// The estimator's choice for every batch item: the point of highest confidence, its
/// normalised quaternion and `p_i + t_i`, with that confidence. `clouds[b]` is item b's cloud
/// (metres). Each output tensor is read back to the host once for the whole batch.
pub fn best_hypotheses(out: &PoseOutput, clouds: &[&[[f32; 3]]]) -> Vec<(MetricPose, f64)> {
    let [_, n, _] = out.confidence.dims();
    let host = |t: &Tensor<3>| -> Vec<f32> {
        t.clone()
            .into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .expect("f32 network outputs")
    };
    let conf = host(&out.confidence);
    let rot = host(&out.rotation);
    let tra = host(&out.translation);
    clouds
        .iter()
        .enumerate()
        .map(|(b, points_m)| {
            let conf = &conf[b * n..(b + 1) * n];
            let rot = &rot[4 * b * n..4 * (b + 1) * n];
            let tra = &tra[3 * b * n..3 * (b + 1) * n];
            // First index of the maximum, as torch.max reports it.
            let best = (0..n).fold(0, |best, i| if conf[i] > conf[best] { i } else { best });
            let q = Quaternion::new(
                rot[4 * best] as f64,
                rot[4 * best + 1] as f64,
                rot[4 * best + 2] as f64,
                rot[4 * best + 3] as f64,
            )
            .normalized();
            let p = points_m[best];
            let t_m = DVec3::new(
                p[0] as f64 + tra[3 * best] as f64,
                p[1] as f64 + tra[3 * best + 1] as f64,
                p[2] as f64 + tra[3 * best + 2] as f64,
            );
            (MetricPose { q, t_m }, conf[best] as f64)
        })
        .collect()
}

/// The cloud in the object frame of `pose`: `R^T (p - t)`, as f32 for the refiner.
pub fn to_object_frame(points_m: &[[f32; 3]], pose: &MetricPose) -> Vec<f32> {
    let rt = pose.rotation().transpose();
    points_m
        .iter()
        .flat_map(|p| {
            let v = rt * (DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) - pose.t_m);
            [v.x as f32, v.y as f32, v.z as f32]
        })
        .collect()
}

/// `T <- T * T2` for the refiner's correction `(q2, t2)`, the rotation read back with Gohlke's
/// precise `quaternion_from_matrix` (w >= 0).
pub fn compose(pose: &MetricPose, q2: Quaternion, t2_m: DVec3) -> MetricPose {
    let m = pose.to_mat4()
        * MetricPose {
            q: q2.normalized(),
            t_m: t2_m,
        }
        .to_mat4();
    let r = DMat3::from_mat4(m);
    MetricPose {
        q: Quaternion::from_matrix(r),
        t_m: m.w_axis.truncate(),
    }
}

/// Runs `iterations` refinement steps for a batch of objects sharing one point count:
/// `clouds[b]` (camera frame, metres), `emb [B, E, N]`, `obj [B]`, starting poses `poses[b]`.
/// Returns the pose after every iteration, `[iteration][b]`.
pub fn refine(
    refiner: &PoseRefineNet,
    clouds: &[&[[f32; 3]]],
    emb: Tensor<3>,
    obj: Tensor<1, Int>,
    poses: &[MetricPose],
    iterations: usize,
) -> Vec<Vec<MetricPose>> {
    let device = emb.device();
    let b = clouds.len();
    let n = clouds.first().map_or(0, |c| c.len());
    let mut current = poses.to_vec();
    let mut history = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let moved: Vec<f32> = clouds
            .iter()
            .zip(&current)
            .flat_map(|(cloud, pose)| to_object_frame(cloud, pose))
            .collect();
        let points = Tensor::<3>::from_data(TensorData::new(moved, [b, n, 3]), &device);
        let (q, t) = refiner.forward(points, emb.clone(), obj.clone());
        let q = q
            .into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .expect("f32 quaternions");
        let t = t
            .into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .expect("f32 translations");
        current = current
            .iter()
            .enumerate()
            .map(|(i, pose)| {
                let q2 = Quaternion::new(
                    q[4 * i] as f64,
                    q[4 * i + 1] as f64,
                    q[4 * i + 2] as f64,
                    q[4 * i + 3] as f64,
                );
                let t2 = DVec3::new(t[3 * i] as f64, t[3 * i + 1] as f64, t[3 * i + 2] as f64);
                compose(pose, q2, t2)
            })
            .collect();
        history.push(current.clone());
    }
    history
}
