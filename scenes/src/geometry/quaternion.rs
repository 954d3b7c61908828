//! Unit quaternions in DenseFusion's scalar-first order.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// A rotation quaternion `(w, x, y, z)`, scalar first, as DenseFusion and Gohlke's
/// `transformations.py` store it. `q` and `-q` are the same rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Quaternion {
    pub const IDENTITY: Quaternion = Quaternion {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };

    pub fn new(w: f64, x: f64, y: f64, z: f64) -> Self {
        Quaternion { w, x, y, z }
    }

    /// From `[w, x, y, z]`.
    pub fn from_array(q: [f64; 4]) -> Self {
        Quaternion::new(q[0], q[1], q[2], q[3])
    }

    /// As `[w, x, y, z]`.
    pub fn to_array(self) -> [f64; 4] {
        [self.w, self.x, self.y, self.z]
    }

    /// Rotation of `angle_rad` radians about `axis` (need not be normalised).
    pub fn from_axis_angle(axis: DVec3, angle_rad: f64) -> Self {
        let a = axis.normalize_or_zero();
        let (s, c) = (angle_rad * 0.5).sin_cos();
        Quaternion::new(c, a.x * s, a.y * s, a.z * s)
    }

    pub fn norm(self) -> f64 {
        (self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z).sqrt()
    }

    /// Scaled to unit length (the network's raw outputs are not unit quaternions).
    pub fn normalized(self) -> Self {
        let n = self.norm();
        Quaternion::new(self.w / n, self.x / n, self.y / n, self.z / n)
    }

    /// The rotation matrix of the normalised quaternion: DenseFusion's formula
    /// `[[1-2(y²+z²), 2(xy-wz), 2(xz+wy)], [2(xy+wz), 1-2(x²+z²), 2(yz-wx)], [2(xz-wy), 2(yz+wx), 1-2(x²+y²)]]`.
    pub fn to_matrix(self) -> DMat3 {
        let Quaternion { w, x, y, z } = self.normalized();
        DMat3::from_cols_array_2d(&[
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y + w * z),
                2.0 * (x * z - w * y),
            ],
            [
                2.0 * (x * y - w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z + w * x),
            ],
            [
                2.0 * (x * z + w * y),
                2.0 * (y * z - w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ])
    }

    /// Gohlke's `quaternion_from_matrix(M, isprecise=True)`: the trace branch when the trace is
    /// positive, otherwise the branch on the largest diagonal element, which stays accurate near
    /// 180 degree rotations. The result is sign-normalised so that `w >= 0`.
    pub fn from_matrix(m: DMat3) -> Self {
        // a(i, j): row i, column j.
        let a = |i: usize, j: usize| m.col(j)[i];
        let trace = a(0, 0) + a(1, 1) + a(2, 2) + 1.0;
        let mut q = [0.0f64; 4]; // [w, x, y, z]
        let t;
        if trace > 1.0 {
            t = trace;
            q[0] = t;
            q[3] = a(1, 0) - a(0, 1);
            q[2] = a(0, 2) - a(2, 0);
            q[1] = a(2, 1) - a(1, 2);
        } else {
            let (mut i, mut j, mut k) = (0, 1, 2);
            if a(1, 1) > a(0, 0) {
                (i, j, k) = (1, 2, 0);
            }
            if a(2, 2) > a(i, i) {
                (i, j, k) = (2, 0, 1);
            }
            t = a(i, i) - (a(j, j) + a(k, k)) + 1.0;
            let mut v = [0.0f64; 4]; // [x, y, z, w]
            v[i] = t;
            v[j] = a(i, j) + a(j, i);
            v[k] = a(k, i) + a(i, k);
            v[3] = a(k, j) - a(j, k);
            q = [v[3], v[0], v[1], v[2]];
        }
        let s = 0.5 / t.sqrt();
        let mut out = Quaternion::new(q[0] * s, q[1] * s, q[2] * s, q[3] * s);
        if out.w < 0.0 {
            out = Quaternion::new(-out.w, -out.x, -out.y, -out.z);
        }
        out
    }
}

impl std::ops::Mul for Quaternion {
    type Output = Quaternion;

    /// Hamilton product `self * other` (apply `other` first).
    fn mul(self, o: Quaternion) -> Quaternion {
        Quaternion::new(
            self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        )
    }
}

impl Quaternion {
    /// The inverse rotation (conjugate divided by the squared norm).
    pub fn inverse(self) -> Quaternion {
        let n2 = self.norm().powi(2);
        Quaternion::new(self.w / n2, -self.x / n2, -self.y / n2, -self.z / n2)
    }

    /// Rotation angle in radians between `self` and `other`, in `[0, pi]`.
    pub fn angle_to(self, other: Quaternion) -> f64 {
        let (a, b) = (self.normalized(), other.normalized());
        let dot = (a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z)
            .abs()
            .min(1.0);
        2.0 * dot.acos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat_close(a: DMat3, b: DMat3, tol: f64) -> bool {
        a.to_cols_array()
            .iter()
            .zip(b.to_cols_array())
            .all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn matrix_formula_matches_densefusion_layout() {
        // 90 degrees about z: x -> y.
        let q = Quaternion::from_axis_angle(DVec3::Z, std::f64::consts::FRAC_PI_2);
        let r = q.to_matrix();
        let v = r * DVec3::X;
        assert!((v - DVec3::Y).length() < 1e-12, "{v}");
        // Row 0, column 1 is 2(xy - wz) = -1 for this rotation.
        assert!((r.col(1).x + 1.0).abs() < 1e-12);
    }

    #[test]
    fn round_trip_random_and_near_half_turn() {
        let axes = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(-0.3, 0.9, -0.2),
            DVec3::new(1.0, 1.0, 1.0),
        ];
        let angles = [
            0.0,
            1e-9,
            0.3,
            1.0,
            2.5,
            std::f64::consts::PI - 1e-9,
            std::f64::consts::PI,
            -std::f64::consts::PI + 1e-6,
        ];
        for axis in axes {
            for angle in angles {
                let q = Quaternion::from_axis_angle(axis, angle);
                let r = q.to_matrix();
                let back = Quaternion::from_matrix(r);
                assert!(back.w >= 0.0);
                assert!((back.norm() - 1.0).abs() < 1e-12);
                assert!(
                    mat_close(back.to_matrix(), r, 1e-12),
                    "axis {axis} angle {angle}"
                );
                assert!(q.angle_to(back) < 1e-7, "axis {axis} angle {angle}");
            }
        }
    }

    #[test]
    fn product_matches_matrix_product() {
        let a = Quaternion::from_axis_angle(DVec3::new(1.0, 2.0, 0.5), 0.7);
        let b = Quaternion::from_axis_angle(DVec3::new(-1.0, 0.2, 0.5), 2.1);
        assert!(mat_close(
            (a * b).to_matrix(),
            a.to_matrix() * b.to_matrix(),
            1e-12
        ));
        assert!(mat_close(
            (a * a.inverse()).to_matrix(),
            DMat3::IDENTITY,
            1e-12
        ));
    }
}
