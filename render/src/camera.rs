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
