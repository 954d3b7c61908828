//! The pinhole camera: primary rays whose parameter is z-depth.

use glam::{Affine3A, DVec3, Vec3A};
use obvhs::ray::Ray;
use scenes::{Intrinsics, Pose};

/// A calibrated camera placed in the world.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    pub intrinsics: Intrinsics,
    /// World-to-camera pose (BOP's `cam_R_w2c`, `cam_t_w2c` in mm), OpenCV axes.
    pub world_to_camera: Pose,
}

impl Camera {
    pub fn new(intrinsics: Intrinsics, world_to_camera: Pose) -> Self {
        Camera {
            intrinsics,
            world_to_camera,
        }
    }

    /// Camera centre in world coordinates (mm).
    pub fn centre(&self) -> DVec3 {
        self.world_to_camera.inverse().t_mm
    }

    /// The camera-to-world transform as an f32 affine map (mm).
    pub fn camera_to_world(&self) -> Affine3A {
        pose_to_affine(&self.world_to_camera.inverse())
    }

    /// The ray through continuous pixel coordinates `(u, v)` (pixel centres at integers). Its
    /// direction has camera-frame z = 1, so a hit's `t` is the z-depth in mm, as BOP stores it.
    pub fn ray(&self, c2w: &Affine3A, u: f64, v: f64) -> Ray {
        let d = self.intrinsics.ray_direction(u, v);
        let dir = c2w.transform_vector3a(Vec3A::new(d.x as f32, d.y as f32, d.z as f32));
        Ray::new(c2w.translation, dir, 0.0, f32::INFINITY)
    }
}

/// A rigid pose (mm) as an f32 affine transform.
pub fn pose_to_affine(p: &Pose) -> Affine3A {
    Affine3A::from_mat3_translation(p.r.as_mat3(), p.t_mm.as_vec3())
}

/// The pixel range a world-space box covers in the image, and its nearest z-depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenBox {
    /// Inclusive pixel range (may extend past the image).
    pub u0: i64,
    pub v0: i64,
    pub u1: i64,
    pub v1: i64,
    /// Smallest camera-frame z of the box (mm): no point of the box is nearer.
    pub z_near: f32,
}

impl Camera {
    /// Projects a world-space box (mm). `None` when part of it lies behind the camera plane
    /// (its projection is then unbounded).
    pub fn project_box(&self, b: &obvhs::aabb::Aabb) -> Option<ScreenBox> {
        let k = &self.intrinsics;
        let (mut u0, mut v0) = (f64::INFINITY, f64::INFINITY);
        let (mut u1, mut v1) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut z_near = f64::INFINITY;
        for i in 0..8 {
            let p = DVec3::new(
                if i & 1 == 0 { b.min.x } else { b.max.x } as f64,
                if i & 2 == 0 { b.min.y } else { b.max.y } as f64,
                if i & 4 == 0 { b.min.z } else { b.max.z } as f64,
            );
            let c = self.world_to_camera.transform_point(p);
            let uv = k.project(c)?;
            z_near = z_near.min(c.z);
            u0 = u0.min(uv.x);
            v0 = v0.min(uv.y);
            u1 = u1.max(uv.x);
            v1 = v1.max(uv.y);
        }
        // Pixel centres inside the continuous range; one pixel of margin for rounding.
        Some(ScreenBox {
            u0: u0.floor() as i64 - 1,
            v0: v0.floor() as i64 - 1,
            u1: u1.ceil() as i64 + 1,
            v1: v1.ceil() as i64 + 1,
            z_near: (z_near * (1.0 - 1e-6)) as f32,
        })
    }
}
