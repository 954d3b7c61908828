//! Rigid poses: rotation plus translation in millimetres.

use glam::{DMat3, DMat4, DVec3};
use serde::{Deserialize, Serialize};

use super::Quaternion;

/// A rigid transform `p' = R p + t`, with `t` in **millimetres** (the BOP file convention).
///
/// As an object pose it maps model coordinates to camera coordinates (BOP's `cam_R_m2c`,
/// `cam_t_m2c`); as a camera pose, world to camera (`cam_R_w2c`, `cam_t_w2c`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Rotation matrix (orthonormal, determinant +1).
    pub r: DMat3,
    /// Translation in millimetres.
    pub t_mm: DVec3,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        r: DMat3::IDENTITY,
        t_mm: DVec3::ZERO,
    };

    pub fn new(r: DMat3, t_mm: DVec3) -> Self {
        Pose { r, t_mm }
    }

    /// From a quaternion (scalar first) and a translation in millimetres.
    pub fn from_quaternion(q: Quaternion, t_mm: DVec3) -> Self {
        Pose::new(q.to_matrix(), t_mm)
    }

    /// The rotation as a scalar-first unit quaternion with `w >= 0`.
    pub fn quaternion(&self) -> Quaternion {
        Quaternion::from_matrix(self.r)
    }

    /// From BOP's row-major 9-vector and a translation in millimetres.
    pub fn from_row_major(r: [f64; 9], t_mm: [f64; 3]) -> Self {
        // glam is column-major: the row-major array read as columns is R transposed.
        Pose::new(
            DMat3::from_cols_array(&r).transpose(),
            DVec3::from_array(t_mm),
        )
    }

    /// Rotation as BOP's row-major 9-vector.
    pub fn r_row_major(&self) -> [f64; 9] {
        self.r.transpose().to_cols_array()
    }

    /// `self ∘ other`: apply `other`, then `self` (`R = R1 R2`, `t = R1 t2 + t1`).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose::new(self.r * other.r, self.r * other.t_mm + self.t_mm)
    }

    /// The inverse transform (`Rᵀ`, `-Rᵀ t`).
    pub fn inverse(&self) -> Pose {
        let rt = self.r.transpose();
        Pose::new(rt, -(rt * self.t_mm))
    }

    /// Applies the pose to a point in millimetres.
    pub fn transform_point(&self, p_mm: DVec3) -> DVec3 {
        self.r * p_mm + self.t_mm
    }

    /// Rotates a direction (no translation).
    pub fn transform_vector(&self, v: DVec3) -> DVec3 {
        self.r * v
    }

    /// Translation in metres (DenseFusion's network convention).
    pub fn t_m(&self) -> DVec3 {
        self.t_mm / 1000.0
    }

    /// The 4x4 homogeneous matrix (translation in millimetres).
    pub fn to_mat4(&self) -> DMat4 {
        DMat4::from_cols(
            self.r.col(0).extend(0.0),
            self.r.col(1).extend(0.0),
            self.r.col(2).extend(0.0),
            self.t_mm.extend(1.0),
        )
    }

    /// From a 4x4 homogeneous matrix (translation in millimetres; the last row is ignored).
    pub fn from_mat4(m: DMat4) -> Self {
        Pose::new(
            DMat3::from_cols(
                m.col(0).truncate(),
                m.col(1).truncate(),
                m.col(2).truncate(),
            ),
            m.col(3).truncate(),
        )
    }

    /// Largest deviation of `RᵀR` from the identity: 0 for an exact rotation.
    pub fn orthonormality_error(&self) -> f64 {
        let e = self.r.transpose() * self.r - DMat3::IDENTITY;
        e.to_cols_array().iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// Rotation angle (radians) and translation distance (mm) between two poses.
    pub fn distance_to(&self, other: &Pose) -> (f64, f64) {
        let angle = self.quaternion().angle_to(other.quaternion());
        (angle, (self.t_mm - other.t_mm).length())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Pose {
        Pose::from_quaternion(
            Quaternion::from_axis_angle(DVec3::new(0.2, -1.0, 0.4), 1.3),
            DVec3::new(12.0, -30.5, 640.0),
        )
    }

    #[test]
    fn inverse_composes_to_identity() {
        let p = sample();
        for q in [p.compose(&p.inverse()), p.inverse().compose(&p)] {
            let (angle, dist) = q.distance_to(&Pose::IDENTITY);
            assert!(angle < 1e-7 && dist < 1e-9, "{q:?}");
        }
    }

    #[test]
    fn compose_applies_right_first() {
        let a = sample();
        let b = Pose::from_quaternion(
            Quaternion::from_axis_angle(DVec3::X, 0.4),
            DVec3::new(1.0, 2.0, 3.0),
        );
        let p = DVec3::new(5.0, -7.0, 11.0);
        let direct = a.transform_point(b.transform_point(p));
        assert!((a.compose(&b).transform_point(p) - direct).length() < 1e-9);
    }

    #[test]
    fn row_major_round_trip_and_layout() {
        let p = sample();
        let rm = p.r_row_major();
        // Element (0, 1) is the second entry of the row-major list.
        assert_eq!(rm[1], p.r.col(1).x);
        let back = Pose::from_row_major(rm, p.t_mm.to_array());
        assert_eq!(back, p);
        assert_eq!(Pose::from_mat4(p.to_mat4()), p);
        assert!(p.orthonormality_error() < 1e-12);
    }
}
