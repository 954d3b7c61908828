//! Pinhole camera intrinsics in the OpenCV convention.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels. OpenCV convention: the centre of pixel (column `u`, row `v`)
/// is at the continuous image coordinate `(u, v)`, so `u = fx X / Z + cx` lands on integer
/// values at pixel centres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Intrinsics {
    /// YCB-Video camera 1 (its synthetic data and real videos 0000-0059), 640x480.
    pub const YCBV_CAMERA_1: Intrinsics = Intrinsics {
        fx: 1066.778,
        fy: 1067.487,
        cx: 312.9869,
        cy: 241.3109,
        width: 640,
        height: 480,
    };
    /// YCB-Video camera 2 (real videos 0060 and later), 640x480.
    pub const YCBV_CAMERA_2: Intrinsics = Intrinsics {
        fx: 1077.836,
        fy: 1078.189,
        cx: 323.7872,
        cy: 279.6921,
        width: 640,
        height: 480,
    };
    /// The LineMod (Kinect) camera, 640x480.
    pub const LINEMOD: Intrinsics = Intrinsics {
        fx: 572.4114,
        fy: 573.57043,
        cx: 325.2611,
        cy: 242.04899,
        width: 640,
        height: 480,
    };

    /// The 3x3 matrix `K` as BOP's row-major 9-vector.
    pub fn k_row_major(&self) -> [f64; 9] {
        [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]
    }

    /// From BOP's row-major `cam_K`. Returns `None` if it has skew or is not a pinhole matrix.
    pub fn from_k_row_major(k: [f64; 9], width: u32, height: u32) -> Option<Self> {
        let pinhole = k[1] == 0.0 && k[3] == 0.0 && k[6] == 0.0 && k[7] == 0.0 && k[8] == 1.0;
        (pinhole && k[0] > 0.0 && k[4] > 0.0).then_some(Intrinsics {
            fx: k[0],
            fy: k[4],
            cx: k[2],
            cy: k[5],
            width,
            height,
        })
    }

    /// Projects a camera-frame point (any length unit) to continuous pixel coordinates
    /// `(u, v)`. `None` behind or on the camera plane.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        (p.z > 0.0)
            .then(|| DVec2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// Back-projects pixel coordinates `(u, v)` at z-depth `z` to the camera frame; the result
    /// is in the unit of `z`.
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> DVec3 {
        DVec3::new((u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z)
    }

    /// The camera-frame direction through `(u, v)` with z = 1: a ray along it has its
    /// parameter equal to z-depth.
    pub fn ray_direction(&self, u: f64, v: f64) -> DVec3 {
        self.back_project(u, v, 1.0)
    }

    /// Whether continuous coordinates fall inside the image (pixel centres 0..width-1 and
    /// their half-pixel borders).
    pub fn contains(&self, uv: DVec2) -> bool {
        uv.x >= -0.5
            && uv.y >= -0.5
            && uv.x < self.width as f64 - 0.5
            && uv.y < self.height as f64 - 0.5
    }

    /// The intrinsics of the same camera with the image resized by `factor` (pixel centres
    /// stay at integer coordinates: `c' = (c + 0.5) s - 0.5`).
    pub fn scaled(&self, factor: f64) -> Intrinsics {
        Intrinsics {
            fx: self.fx * factor,
            fy: self.fy * factor,
            cx: (self.cx + 0.5) * factor - 0.5,
            cy: (self.cy + 0.5) * factor - 0.5,
            width: (self.width as f64 * factor).round() as u32,
            height: (self.height as f64 * factor).round() as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_back_project_round_trip() {
        let k = Intrinsics::YCBV_CAMERA_1;
        for &(u, v, z) in &[
            (0.0, 0.0, 500.0),
            (639.0, 479.0, 1200.0),
            (312.9869, 241.3109, 1.0),
            (100.25, 37.5, 733.3),
        ] {
            let p = k.back_project(u, v, z);
            assert_eq!(p.z, z);
            let uv = k.project(p).unwrap();
            assert!(
                (uv.x - u).abs() < 1e-9 && (uv.y - v).abs() < 1e-9,
                "{uv} vs {u},{v}"
            );
        }
        assert!(k.project(DVec3::new(1.0, 1.0, 0.0)).is_none());
        assert!(k.project(DVec3::new(1.0, 1.0, -5.0)).is_none());
    }

    #[test]
    fn principal_point_is_a_pixel_coordinate() {
        let k = Intrinsics::LINEMOD;
        let uv = k.project(DVec3::new(0.0, 0.0, 1000.0)).unwrap();
        assert_eq!(uv, DVec2::new(k.cx, k.cy));
        assert_eq!(
            Intrinsics::from_k_row_major(k.k_row_major(), 640, 480),
            Some(k)
        );
        let half = k.scaled(0.5);
        // The offset of the principal point from the image centre (319.5) halves.
        assert!((half.cx - (159.5 + (k.cx - 319.5) * 0.5)).abs() < 1e-12);
        assert_eq!((half.width, half.height), (320, 240));
        assert_eq!(half.cx, (k.cx + 0.5) * 0.5 - 0.5);
    }
}
